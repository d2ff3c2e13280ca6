cmake_minimum_required(VERSION 3.20)
# The version is written once, in the Python package's python/wamsep/_version.py (which
# `pip install ./python` reads too: pyproject.toml); the project takes it from there and generates
# wamsep/version.hpp (the CLI's `--version` and the outputs' "tool", the extension's __version__).
file(STRINGS python/wamsep/_version.py wam_version_line REGEX "^__version__ = \"[0-9]+\\.[0-9]+\\.[0-9]+\"$")
string(REGEX REPLACE "^__version__ = \"([0-9.]+)\"$" "\\1" WAM_VERSION "${wam_version_line}")
if(NOT WAM_VERSION MATCHES "^[0-9]+\\.[0-9]+\\.[0-9]+$")
  message(FATAL_ERROR "python/wamsep/_version.py: expected a line __version__ = \"X.Y.Z\"")
endif()
project(wam_separability VERSION ${WAM_VERSION} LANGUAGES C CXX)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS python/wamsep/_version.py)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(WAM_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(WAM_BUILD_TESTS "Build the Catch2 test suite" ON)
option(WAM_BUILD_BENCH "Build the benchmarks in bench/" ON)
# MPI (README "MPI"): -DWAM_MPI=ON makes wam-separability an MPI program (mpirun -n R splits the
# sweeps and the bases between ranks). Without it the CLI has no MPI in it; where MPI is installed
# the tests still build the same CLI with MPI as tests/wam-separability-mpi (the library objects
# shared, only main.cpp and parallel/ compiled for it) and run the MPI tests against it.
option(WAM_MPI "Build wam-separability as an MPI program" OFF)
option(WAM_MPI_TESTS "Where MPI is installed, build tests/wam-separability-mpi and run the MPI tests" ON)

option(WAM_STATIC_DEPS "Link HDF5 and Boost.Program_options statically" ON)
if(WAM_STATIC_DEPS)
  # Debian's shared libhdf5 links libcurl (its S3 driver), which loads ~30 more libraries at every
  # start (~18 ms, a tenth of a paper-scale sweep); the static archive pulls in only what we call,
  # and --as-needed then drops the unused shared dependencies it lists.
  set(HDF5_USE_STATIC_LIBRARIES ON)
  set(Boost_USE_STATIC_LIBS ON)
  add_link_options(-Wl,--as-needed)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Spectra REQUIRED PATHS /usr/share/spectra/cmake)
find_package(Boost REQUIRED COMPONENTS program_options)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
if(WAM_MPI)
  find_package(MPI REQUIRED COMPONENTS C)
elseif(WAM_MPI_TESTS AND WAM_BUILD_TESTS)
  find_package(MPI QUIET COMPONENTS C)
endif()
include(GNUInstallDirs)

# The Python interpreter used by the differential tests: Debian's, which has
# numpy / h5py / scikit-learn from apt (a pyenv shim on PATH may not).
set(WAM_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with numpy, h5py, scikit-learn")

# libFuzzer target tests/fuzz (README.md, "Fuzzing"): every library is built with coverage
# instrumentation, AddressSanitizer and UndefinedBehaviorSanitizer. Needs clang.
option(WAM_FUZZ "Build the libFuzzer target tests/fuzz with ASan + UBSan (clang)" OFF)
if(WAM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# The Python package (python/, wamsep): where it goes, WAM_BUILD_PYTHON (its compiled extension) and
# what the extension needs of the libraries.
include(python/configure.cmake)

add_library(wam_warnings INTERFACE)
# -W(maybe-)uninitialized: GCC 12 false positives in its own AVX-512 intrinsics headers, inlined from Eigen.
target_compile_options(wam_warnings INTERFACE -Wall -Wextra -Wpedantic -Werror=switch $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>
                       -Wno-uninitialized)
if(WAM_NATIVE)
  target_compile_options(wam_warnings INTERFACE -march=native)
endif()

# The public API (include/wamsep/, installed) and the HDF5 headers, which only io/ may see.
add_library(wam_api INTERFACE)
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/wamsep/version.hpp @ONLY)
target_include_directories(wam_api INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                             $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
                                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(wam_api INTERFACE Eigen3::Eigen)
# The public types hold Eigen matrices made inside the library (built with -march=native: 64-byte
# aligned allocations on AVX-512) and freed by the caller: both sides must agree on the alignment,
# whatever SIMD flags the caller compiles with. 64 is what AVX-512 builds use anyway.
target_compile_definitions(wam_api INTERFACE EIGEN_MAX_ALIGN_BYTES=64)
add_library(wam_hdf5_headers INTERFACE)
target_include_directories(wam_hdf5_headers SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(wam_hdf5_headers INTERFACE ${HDF5_DEFINITIONS})

include(cmake/WamLayers.cmake)
add_subdirectory(io)
add_subdirectory(pca)
add_subdirectory(svm)
add_subdirectory(analysis)
if(MPI_C_FOUND)
  add_subdirectory(parallel)
endif()
add_subdirectory(cli)

include(cmake/WamInstall.cmake)

if(WAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(python)  # after enable_testing(): python/tests registers CTest tests
if(WAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(WAM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
