# cli: parses arguments and prints. Every source but main.cpp is one object library, so that the
# MPI CLI (tests/wam-separability-mpi, or wam-separability itself with -DWAM_MPI=ON) shares them.
wam_own_view(wam_cli cli root)
add_library(wam_cli_objects OBJECT
  analyze_command.cpp basis_command.cpp calibration.cpp verdict_output.cpp reach_input.cpp child_process.cpp command.cpp contained_open.cpp deprecated_options.cpp dynamics_command.cpp
  figure_renderer.cpp inspect_command.cpp lqr_command.cpp metric_options.cpp name_suggestion.cpp option_groups.cpp option_lists.cpp output_option.cpp
  overlap_command.cpp
  rank_inputs.cpp rank_output.cpp
  pairwise_command.cpp parameter_flags.cpp
  pairwise_output.cpp predict_command.cpp report_markdown.cpp report_parts.cpp separability_command.cpp synth_command.cpp
  text_table.cpp)
target_include_directories(wam_cli_objects PRIVATE ${root}/own)
target_link_libraries(wam_cli_objects PRIVATE wam_analysis Boost::program_options fmt::fmt wam_warnings)
target_compile_definitions(wam_cli_objects PRIVATE
  WAM_DEFAULT_PYTHON="${WAM_PYTHON}"
  WAM_DEFAULT_NOTEBOOK_DIR="${PROJECT_SOURCE_DIR}/notebooks")

# wam_cli_executable(<target> [MPI]): main.cpp and the objects; MPI: with parallel/'s MpiJob.
function(wam_cli_executable target)
  cmake_parse_arguments(ARG "MPI" "" "" ${ARGN})
  add_executable(${target} main.cpp $<TARGET_OBJECTS:wam_cli_objects>)
  target_include_directories(${target} PRIVATE ${root}/own)
  target_link_libraries(${target} PRIVATE wam_analysis Boost::program_options fmt::fmt wam_warnings)
  if(ARG_MPI)
    target_link_libraries(${target} PRIVATE wam_parallel)
    target_compile_definitions(${target} PRIVATE WAM_MPI)
  endif()
endfunction()

if(WAM_MPI)
  wam_cli_executable(wam-separability MPI)
else()
  wam_cli_executable(wam-separability)
endif()

# The MPI CLI the MPI tests run (tests/mpi), beside the MPI-free wam-separability of a plain build.
if(NOT WAM_MPI AND MPI_C_FOUND AND WAM_BUILD_TESTS AND WAM_MPI_TESTS)
  wam_cli_executable(wam-separability-mpi MPI)
  set_target_properties(wam-separability-mpi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
endif()
