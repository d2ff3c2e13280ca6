# io: reads and writes files, nothing else.
file(GLOB WAM_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(wam_io STATIC ${WAM_IO_SOURCES})
target_include_directories(wam_io PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(wam_io SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(wam_io PUBLIC Eigen3::Eigen fmt::fmt ${HDF5_C_LIBRARIES} PRIVATE wam_warnings)
target_compile_definitions(wam_io PUBLIC ${HDF5_DEFINITIONS})
