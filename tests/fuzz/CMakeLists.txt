# The libFuzzer target (top-level option WAM_FUZZ; README.md, "Fuzzing").
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "WAM_FUZZ needs clang (libFuzzer): -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14")
endif()
add_executable(fuzz_dump_reader fuzz_dump_reader.cpp)
target_include_directories(fuzz_dump_reader PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(fuzz_dump_reader PRIVATE wam_io wam_warnings)
target_link_options(fuzz_dump_reader PRIVATE -fsanitize=fuzzer)
