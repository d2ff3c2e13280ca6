# cli: parses arguments and prints.
file(GLOB WAM_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(wam-separability ${WAM_CLI_SOURCES})
target_link_libraries(wam-separability PRIVATE wam_analysis Boost::program_options wam_warnings)
target_compile_definitions(wam-separability PRIVATE
  WAM_DEFAULT_PYTHON="${WAM_PYTHON}"
  WAM_DEFAULT_NOTEBOOK_DIR="${PROJECT_SOURCE_DIR}/notebooks")
