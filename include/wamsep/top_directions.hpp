#pragma once
// Top-k principal directions of a set of contrastive directions d_k (rows of a P x D matrix).
// Pure numerics on Eigen types; no file or CLI knowledge.
#include <Eigen/Dense>
#include <functional>

#include "wamsep/matrix_types.hpp"

namespace wam::pca {

struct Directions;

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
  // The loss certificate of rows with a flat spectrum (has_flat_gap; docs/method.md, "Flat
  // spectra"), matrix-free route only: where the residual certificate holds and the gap is flat it
  // is called with the candidate directions, the Frobenius norm of their residual block R =
  // A V - V Theta (A = X_c' X_c) and the separation delta = theta_k - (theta_k+1 + ||r_k+1||) of
  // the Ritz values from the rest of the spectrum (<= 0: none yet), and returns its bound on the
  // change of the loss over the tolerance; above 1 the residuals are tightened to 1 / (2 x) of
  // what they were and the iteration goes on (where that passes its budget: the Gram route, exact).
  // Empty (default): today's residual certificate only.
  std::function<double(const Directions& candidate, double residual_norm, double separation)> loss_check;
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
  // sigma_{k+1}, the largest singular value past the k returned (0 where it is numerically zero or
  // there is none). The Gram and covariance routes: exact to the eigensolver's tolerance; krylov: a
  // Ritz value, a lower bound (so relative_gap is an upper bound there).
  double next_singular_value = 0.0;
  // (sigma_c - sigma_{c+1}) / sigma_c at c = min(rank, k), the last direction the data give: in
  // [0, 1]; 1 where the rank ends before k (the next singular value is numerically 0), 0 at rank 0.
  double relative_gap = 0.0;
};

// The rule for "the k-th direction is not a property of the data" (docs/method.md, "Flat spectra"):
// its relative gap is below one standard error of that gap under resampling of the P rows, which
// first-order perturbation theory with Gaussian fourth moments puts at 1 / sqrt(P).
double flat_gap_threshold(Eigen::Index rows);
// relative_gap < flat_gap_threshold(rows), for a set of rank >= 1 (rank 0 has no direction to judge).
bool has_flat_gap(const Directions& directions, Eigen::Index rows);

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
