# pca: pure numerics on Eigen types (top-k directions, randomized SVD over a row-block source).
wam_layer_library(wam_pca LAYER pca
  SOURCES
    gram_operator_pass.cpp orthonormal_basis.cpp projection.cpp randomized_svd.cpp small_matrix_kernels.cpp
    top_directions.cpp top_eigenpairs.cpp block_krylov.cpp
  EXPORTED_HEADERS gram_operator_pass.hpp normal_sampler.hpp projection.hpp small_matrix_kernels.hpp top_eigenpairs.hpp
  PRIVATE_LIBRARIES Spectra::Spectra)
