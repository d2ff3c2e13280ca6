# python: the package wamsep (README.md, "From PyTorch" and "Python binding"), assembled in
# build/python/wamsep/ (WAM_PYTHON_PATH, the folder to put on PYTHONPATH) and installed by
# `cmake --install build --prefix P` under P/WAM_PYTHON_INSTALL_DIR:
# * the pure-Python modules python/wamsep/*.py (capture, streaming dump writer, basis reader,
#   steering, the small DiT), copied at build time; they need numpy, h5py and torch only;
# * with WAM_BUILD_PYTHON, the compiled extension wamsep._core (pybind11) over the same static
#   libraries as the CLI, compiled position-independent for it (top-level CMakeLists.txt), so that
#   it runs the CLI's object code: the same numbers, bit for bit. Debian's libhdf5.a is not
#   position-independent, so it links the shared libhdf5 (WAM_SHARED_HDF5, see the top level), the
#   one h5py loads too. Without it the package imports and its analysis functions raise ImportError.
set(WAM_PYTHON_MODULES
  __init__.py
  _extension.py
  _version.py
  _contained.py
  _formats.py
  timesteps.py
  tokens.py
  hooks.py
  capture.py
  dump_writer.py
  bases.py
  gains.py
  steering.py
  dynamics.py
  tinydit.py
  reach.py
  reach_table.py
  gating.py
  sequential.py
  analysis.py
  episodes.py
  trajectory.py
  py.typed)
set(copied)
foreach(file IN LISTS WAM_PYTHON_MODULES)
  add_custom_command(OUTPUT ${WAM_PYTHON_PATH}/wamsep/${file}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/wamsep/${file}
                             ${WAM_PYTHON_PATH}/wamsep/${file}
                     DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/wamsep/${file}
                     COMMENT "wamsep/${file}" VERBATIM)
  list(APPEND copied ${WAM_PYTHON_PATH}/wamsep/${file})
  install(FILES wamsep/${file} DESTINATION ${WAM_PYTHON_INSTALL_DIR}/wamsep)
endforeach()
add_custom_target(wamsep_python_modules ALL DEPENDS ${copied})

if(WAM_BUILD_PYTHON)
  # The target keeps the name wamsep; the file is wamsep/_core.<ABI>.so.
  pybind11_add_module(wamsep MODULE NO_EXTRAS
    module.cpp
    array_conversion.cpp
    options.cpp
    metric_bindings.cpp
    sweep_bindings.cpp
    basis_bindings.cpp)
  target_link_libraries(wamsep PRIVATE wam_analysis fmt::fmt wam_warnings)
  # The libraries' symbols stay inside the module (nothing else in the process can bind to them).
  target_link_options(wamsep PRIVATE -Wl,--exclude-libs,ALL)
  set_target_properties(wamsep PROPERTIES
    OUTPUT_NAME _core
    WAM_SHARED_HDF5 ON
    LIBRARY_OUTPUT_DIRECTORY ${WAM_PYTHON_PATH}/wamsep)
  add_dependencies(wamsep wamsep_python_modules)
  install(TARGETS wamsep LIBRARY DESTINATION ${WAM_PYTHON_INSTALL_DIR}/wamsep)
endif()

if(WAM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
