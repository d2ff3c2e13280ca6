# python: the module `wamsep` (README.md, "Python binding") over the same static libraries as the
# CLI, compiled position-independent for it (top-level CMakeLists.txt), so that it runs the CLI's
# object code: the same numbers, bit for bit. Debian's libhdf5.a is not position-independent, so
# the module links the shared libhdf5 (WAM_SHARED_HDF5, see the top level), the one h5py loads too.
pybind11_add_module(wamsep MODULE NO_EXTRAS
  module.cpp
  array_conversion.cpp
  options.cpp
  metric_bindings.cpp
  sweep_bindings.cpp
  basis_bindings.cpp)
target_link_libraries(wamsep PRIVATE wam_analysis fmt::fmt wam_warnings)
target_compile_definitions(wamsep PRIVATE WAMSEP_VERSION="${PROJECT_VERSION}")
# The libraries' symbols stay inside the module (nothing else in the process can bind to them).
target_link_options(wamsep PRIVATE -Wl,--exclude-libs,ALL)
set_target_properties(wamsep PROPERTIES
  WAM_SHARED_HDF5 ON
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)

if(WAM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
