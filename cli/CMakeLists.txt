# cli: parses arguments and prints.
wam_own_view(wam-separability cli root)
add_executable(wam-separability
  analyze_command.cpp basis_command.cpp calibration.cpp child_process.cpp command.cpp contained_open.cpp deprecated_options.cpp dynamics_command.cpp figure_renderer.cpp
  inspect_command.cpp lqr_command.cpp main.cpp metric_options.cpp name_suggestion.cpp option_groups.cpp option_lists.cpp output_option.cpp overlap_command.cpp
  pairwise_command.cpp parameter_flags.cpp
  pairwise_output.cpp predict_command.cpp report_markdown.cpp report_parts.cpp separability_command.cpp synth_command.cpp
  text_table.cpp)
target_include_directories(wam-separability PRIVATE ${root}/own)
target_link_libraries(wam-separability PRIVATE wam_analysis Boost::program_options fmt::fmt wam_warnings)
target_compile_definitions(wam-separability PRIVATE
  WAM_DEFAULT_PYTHON="${WAM_PYTHON}"
  WAM_DEFAULT_NOTEBOOK_DIR="${PROJECT_SOURCE_DIR}/notebooks")
