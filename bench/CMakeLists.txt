# Benchmarks: each bench/<name>.cpp is one executable; the scripts beside them run the reference in the same run.
file(GLOB WAM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${WAM_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE wam_analysis fmt::fmt wam_warnings)  # the public API only
endforeach()
