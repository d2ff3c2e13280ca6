#pragma once
// Top-k principal directions of a set of contrastive directions d_k (rows of a P x D matrix).
// Pure numerics on Eigen types; no file or CLI knowledge.
#include <Eigen/Dense>

#include "wamsep/matrix_types.hpp"

namespace wam::pca {

struct DirectionsOptions {
  int k = 3;
  // false (default): keep the mean difference in the data, i.e. top right singular vectors of the
  // stacked d_k ("pairwise" PCA). true: textbook PCA, subtract the mean of the d_k first.
  bool center = false;
  // Singular values at or below this count as zero in the rank (e.g. what float32 rounding of the
  // inputs can produce); the double-precision threshold below applies in any case.
  double noise_floor = 0.0;
};

struct Directions {
  Eigen::MatrixXd V;                         // D x k orthonormal columns (fewer if rank < k: padded, see .cpp)
  Eigen::VectorXd singular_values;           // k
  Eigen::VectorXd explained_variance_ratio;  // k: sigma_i^2 / total squared norm (of centred data if center)
  Eigen::VectorXd mean_difference;           // D: mean of the d_k
  double cos_pc1_mean_difference = 0.0;      // cos(V.col(0), mean_difference), >= 0 by the sign convention
  int rank = 0;                              // numerical rank of the (centred) data, capped at k
};

// Sign convention: PC1 points along the mean difference (positive dot product); every other PC has
// its largest-magnitude component positive. Deterministic for identical input.
Directions top_directions(const FloatRowTable& d, const DirectionsOptions& options = {});
inline Directions top_directions(const Eigen::Ref<const RowMajorMatrixXf>& d, const DirectionsOptions& options = {}) {
  return top_directions(FloatRowTable::of(d), options);
}

}  // namespace wam::pca
