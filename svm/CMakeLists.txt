# svm: pure numerics on Eigen types (linear soft-margin SVM by gradient descent).
wam_layer_library(wam_svm LAYER svm
  SOURCES kkt_polish.cpp linear_svm.cpp small_solver.cpp smoothed_cg.cpp solve_scaled.cpp)
# small_solver.cpp's passes are written as '#pragma omp simd' loops (no OpenMP runtime); -fno-trapping-math lets GCC
# if-convert their clamps (selects of computed values: the results do not change).
set_source_files_properties(small_solver.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd;-fno-trapping-math")
