#pragma once
// Streaming randomized SVD (Halko, Martinsson, Tropp 2011) of a matrix given as row blocks.
// Pure numerics; the matrix is only touched through RowBlockSource::for_each_block.
#include <cstdint>
#include <functional>
#include "wamsep/row_block_source.hpp"

namespace wam::pca {

struct RandomizedSvdOptions {
  int k = 64;
  int oversampling = 10;        // p
  int power_iterations = -1;    // q; -1: the library's default, q = 3
  std::uint64_t seed = 20260101;
  int threads = 1;              // result identical for any value
};

struct RandomizedSvdResult {
  Eigen::MatrixXd V;                // D x k orthonormal top right singular vectors
  Eigen::VectorXd singular_values;  // k, descending
  double total_squared_norm = 0.0;  // ||A||_F^2, for explained variance
  Eigen::Index rows = 0;
  int passes = 0;                   // passes over the source
};

RandomizedSvdResult randomized_svd(const RowBlockSource& source, const RandomizedSvdOptions& options = {});

// The same on a Gram operator given as one pass over the rows (rows x cols): W = A'A Q, and
// ||A||_F^2 into *squared_norm when it is not null; returns the rows visited. The overload above
// passes a GramOperatorPass over its source; a distributed job sums the passes of its ranks' rows.
using GramPass = std::function<Eigen::Index(const Eigen::Ref<const Eigen::MatrixXd>& Q, Eigen::Ref<Eigen::MatrixXd> W,
                                            double* squared_norm)>;
RandomizedSvdResult randomized_svd(Eigen::Index cols, Eigen::Index rows, const GramPass& pass,
                                   const RandomizedSvdOptions& options = {});

}  // namespace wam::pca
