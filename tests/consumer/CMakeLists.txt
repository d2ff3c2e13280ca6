# A project outside the tree that uses wam-separability as an installed package (tests/CMakeLists.txt
# installs the build into a scratch prefix, then configures, builds and runs this against it).
cmake_minimum_required(VERSION 3.20)
project(wam_separability_consumer LANGUAGES CXX)
# No CMAKE_CXX_STANDARD here: the package's target asks for C++20 itself (a compile feature), and
# finds HDF5 on this machine.
find_package(wam_separability 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE wam_separability::wam_separability)
