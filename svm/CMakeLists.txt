# svm: pure numerics on Eigen types (linear soft-margin SVM by gradient descent).
file(GLOB WAM_SVM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(wam_svm STATIC ${WAM_SVM_SOURCES})
target_include_directories(wam_svm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wam_svm PUBLIC Eigen3::Eigen PRIVATE wam_warnings)
# small_solver.cpp's reductions are written as '#pragma omp simd' loops (no OpenMP runtime).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/small_solver.cpp PROPERTIES COMPILE_OPTIONS -fopenmp-simd)
