# Included by the top-level CMakeLists.txt before the libraries are defined: where the package
# wamsep is assembled and installed, the option WAM_BUILD_PYTHON (its compiled extension
# wamsep._core, python/; README.md, "Python binding"), ON by default where Debian's pybind11-dev and
# python3-dev are installed for WAM_PYTHON (and not for WAM_FUZZ), and what the extension needs of
# the libraries' build.
set(Python_EXECUTABLE ${WAM_PYTHON})
find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)

# build/python: the folder to put on PYTHONPATH (it holds the package folder wamsep/).
set(WAM_PYTHON_PATH ${PROJECT_BINARY_DIR}/python)
# Where `cmake --install --prefix P` puts the package, relative to P: WAM_PYTHON's site-packages
# of the posix_prefix scheme (lib/python3.11/site-packages), the layout `pip install --prefix` of
# an upstream Python uses; e.g. -DWAM_PYTHON_INSTALL_DIR=lib/python3/dist-packages for Debian's
# python3 to find it under /usr/local without PYTHONPATH.
set(WAM_PYTHON_SITE lib/python3/site-packages)
if(Python_Interpreter_FOUND)
  execute_process(COMMAND ${Python_EXECUTABLE} -c
                          "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', vars={'base': '', 'platbase': ''}).lstrip('/'))"
                  OUTPUT_VARIABLE WAM_PYTHON_SITE OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE site_result)
  if(NOT site_result EQUAL 0 OR WAM_PYTHON_SITE STREQUAL "")
    set(WAM_PYTHON_SITE lib/python3/site-packages)
  endif()
endif()
set(WAM_PYTHON_INSTALL_DIR ${WAM_PYTHON_SITE} CACHE STRING "Where cmake --install puts the Python package wamsep, relative to the prefix")
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
set(WAM_PYTHON_DEFAULT OFF)
if(pybind11_FOUND AND NOT WAM_FUZZ)
  set(WAM_PYTHON_DEFAULT ON)
endif()
option(WAM_BUILD_PYTHON "Build the compiled extension wamsep._core of the Python package python/" ${WAM_PYTHON_DEFAULT})
if(WAM_BUILD_PYTHON)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "WAM_BUILD_PYTHON needs pybind11 (pybind11-dev) and the headers of ${WAM_PYTHON} (python3-dev)")
  endif()
  # The module links the static libraries the CLI links, so that it runs the same object code.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(WAM_STATIC_DEPS)
    # Debian's libhdf5.a is not position-independent: a target with the property WAM_SHARED_HDF5
    # (the module) links the shared libhdf5 beside it instead; every other target keeps the archive.
    set(WAM_HDF5_ARCHIVE ${HDF5_C_LIBRARIES})
    list(FILTER WAM_HDF5_ARCHIVE INCLUDE REGEX "/libhdf5[^/]*\\.a$")
    string(REGEX REPLACE "\\.a$" ".so" WAM_HDF5_SHARED "${WAM_HDF5_ARCHIVE}")
    if(NOT WAM_HDF5_ARCHIVE OR NOT EXISTS "${WAM_HDF5_SHARED}")
      message(FATAL_ERROR "WAM_BUILD_PYTHON: no shared libhdf5 beside '${WAM_HDF5_ARCHIVE}' (from ${HDF5_C_LIBRARIES}); "
                          "configure with -DWAM_STATIC_DEPS=OFF or -DWAM_BUILD_PYTHON=OFF")
    endif()
    set(WAM_HDF5_FOR_MODULE "$<BOOL:$<TARGET_PROPERTY:WAM_SHARED_HDF5>>")
    set(WAM_HDF5_STATIC_LIBRARIES ${HDF5_C_LIBRARIES})
    set(HDF5_C_LIBRARIES "$<${WAM_HDF5_FOR_MODULE}:${WAM_HDF5_SHARED}>")
    foreach(library IN LISTS WAM_HDF5_STATIC_LIBRARIES)
      list(APPEND HDF5_C_LIBRARIES "$<$<NOT:${WAM_HDF5_FOR_MODULE}>:${library}>")
    endforeach()
  endif()
endif()
