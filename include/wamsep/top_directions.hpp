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
  // Forces a route (tests, benchmarks); by default the size decides (kKrylovRows).
  enum class Route { by_size, gram, covariance, krylov } route = Route::by_size;
};

// How the directions were computed: the P x P Gram matrix X X' (cost ~ P^2 D / 2), the D x D
// covariance X' X (more rows than columns: ~ P D^2 / 2), or the matrix-free block Krylov method on
// the covariance (~ 2 P D per product), which top_directions tries first
// above kKrylovRows rows and keeps where its residual certificate holds within a product budget
// smaller than the explicit route's cost. All three are exact to the same tolerance.
enum class PcaMethod { gram, covariance, krylov };
const char* pca_method_name(PcaMethod method);

struct Directions {
  Eigen::MatrixXd V;                         // D x k; the columns past `rank` hold no direction of the data
  Eigen::VectorXd singular_values;           // k
  Eigen::VectorXd explained_variance_ratio;  // k: sigma_i^2 / total squared norm (of centred data if center)
  Eigen::VectorXd mean_difference;           // D: mean of the d_k
  double cos_pc1_mean_difference = 0.0;      // cos(V.col(0), mean_difference), >= 0 by the sign convention
  int rank = 0;                              // numerical rank of the (centred) data, capped at k
  PcaMethod method = PcaMethod::gram;
};

// Above this many rows top_directions tries the matrix-free route first (unless
// DirectionsOptions::route says otherwise). Where PC2 and PC3 sit in a noise-dominated spectrum
// (the synthetic dumps: relative gaps of ~0.3 %) its certificate takes ~200 products, and the two
// routes cost about the same at 1000 rows, D = 2048 (bench/scaling.py, docs/scaling.md); where
// the spectrum has a gap after PC3 it takes far fewer, so the matrix-free route starts lower.
inline constexpr long kKrylovRows = 640;

// Sign convention: PC1 points along the mean difference (positive dot product); every other PC has
// its largest-magnitude component positive. Deterministic for identical input.
Directions top_directions(const FloatRowTable& d, const DirectionsOptions& options = {});
inline Directions top_directions(const Eigen::Ref<const RowMajorMatrixXf>& d, const DirectionsOptions& options = {}) {
  return top_directions(FloatRowTable::of(d), options);
}

}  // namespace wam::pca
