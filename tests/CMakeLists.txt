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
  # Tests reach every layer's internals (and HDF5, to write damaged files) from the project root.
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE wam_analysis wam_hdf5_headers fmt::fmt Catch2::Catch2 wam_warnings)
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
add_subdirectory(layering)
if(TARGET wam-separability-mpi)
  add_subdirectory(mpi)
endif()

# cmake --install's tree serves a project outside this one (find_package(wam_separability)).
add_test(NAME install.consumer_project
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${PROJECT_BINARY_DIR}/consumer-install
                 -DWORK=${PROJECT_BINARY_DIR}/consumer-build -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DCXX=${CMAKE_CXX_COMPILER} -DDUMP=${PROJECT_SOURCE_DIR}/data/example.h5
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(install.consumer_project PROPERTIES PASS_REGULAR_EXPRESSION "sweep: [0-9]+ rows")
