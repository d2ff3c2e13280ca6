# Included by the top-level CMakeLists.txt before the libraries are defined: the option
# WAM_BUILD_PYTHON (the module wamsep, python/; README.md, "Python binding"), ON by default where
# Debian's pybind11-dev and python3-dev are installed for WAM_PYTHON (and not for WAM_FUZZ), and
# what the module needs of the libraries' build.
set(Python_EXECUTABLE ${WAM_PYTHON})
find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
set(WAM_PYTHON_DEFAULT OFF)
if(pybind11_FOUND AND NOT WAM_FUZZ)
  set(WAM_PYTHON_DEFAULT ON)
endif()
option(WAM_BUILD_PYTHON "Build the Python binding python/ (module wamsep)" ${WAM_PYTHON_DEFAULT})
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
