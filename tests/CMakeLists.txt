find_package(Catch2 REQUIRED)
include(Catch)

add_library(wam_catch_main OBJECT catch_main.cpp)
target_link_libraries(wam_catch_main PUBLIC Catch2::Catch2)

# Fixtures that prepare inputs for the tests (reference data from numpy / scikit-learn, corpora).
# A script may set WAM_TEST_PROPERTIES_<test_name> to properties for that executable's tests.
file(GLOB WAM_TEST_FIXTURES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/*.cmake)
foreach(script ${WAM_TEST_FIXTURES})
  include(${script})
endforeach()

# One executable per component: tests/test_<component>.cpp -> test_<component>.
file(GLOB WAM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(source ${WAM_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source} $<TARGET_OBJECTS:wam_catch_main>)
  target_link_libraries(${name} PRIVATE wam_analysis Catch2::Catch2 wam_warnings)
  target_compile_definitions(${name} PRIVATE
    WAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    WAM_BINARY_DIR="${PROJECT_BINARY_DIR}"
    WAM_CLI="$<TARGET_FILE:wam-separability>"
    WAM_PYTHON="${WAM_PYTHON}")
  add_dependencies(${name} wam-separability)
  catch_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_BINARY_DIR} PROPERTIES ${WAM_TEST_PROPERTIES_${name}})
endforeach()

# Scripts that add their own differential tests against numpy / scikit-learn.
file(GLOB WAM_REFERENCE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/reference/*.cmake)
foreach(script ${WAM_REFERENCE_TESTS})
  include(${script})
endforeach()
