// Exact top-k principal directions of P contrastive directions (P x D, P << D) through the P x P
// Gram matrix, all accumulation in double:
//   X = d (centred if asked), G = X X', G = U diag(lambda) U', sigma = sqrt(lambda),
//   V = X' U / sigma, re-orthonormalised.
// Products of two floats are exact in double, so G carries only double accumulation error; the
// Gram route squares the condition number, which in double still resolves sigma_i / sigma_1 down
// to ~1e-7 (the numerical-rank threshold below), the resolution of float32 input anyway.
// Centring subtracts the double column mean from each float before any product.
//
// Rank deficiency (P < k, identical rows, zero input): columns beyond the numerical rank are a
// deterministic orthonormal completion (complete_orthonormal_basis: the unit vectors least covered
// by the earlier columns, orthogonalised) with singular value 0 and explained variance 0.
// A numerical rank of r means lambda_i > max(8 * P * eps * ||X||_F^2, noise_floor^2) for i < r.
//
// Speed: the float rows are read directly by register-tiled kernels (no double copy of d): 6x
// faster than a double copy and Eigen's SYRK at P = 100, 3.4x at P = 300, 1.3x at P = 1000
// (D = 2048); the eigenpairs of the P x P Gram matrix come from pca/top_eigenpairs (Eigen's dense
// solver, or Spectra's Lanczos above 40 rows). Scratch buffers are per thread and reused across
// calls (first-touching fresh pages is slow on the target machines), so calls from several
// threads at once are safe.
#include "wamsep/top_directions.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <stdexcept>
#include <vector>

#include "pca/block_krylov.hpp"
#include "pca/orthonormal_basis.hpp"
#include "pca/small_matrix_kernels.hpp"
#include "pca/top_eigenpairs.hpp"

namespace wam::pca {
namespace {

// Up to this many rows the Gram route serves tall inputs (P > D) too: the covariance route's fixed
// costs (a D x D matrix) outweigh its smaller count of products there.
constexpr Eigen::Index kMaxTallGramRows = 64;

struct Workspace {
  std::vector<double> converted;  // rows in double (blocks of them on the covariance route, all of them for a small Gram)
  Eigen::MatrixXd gram;
  Eigen::MatrixXd product;  // D x (k + 1)
};

Workspace& thread_workspace() {
  thread_local Workspace workspace;
  return workspace;
}

template <class T>
T* grow(std::vector<T>& buffer, std::size_t size) {
  if (buffer.size() < size) buffer.resize(size);
  return buffer.data();
}

void apply_sign_convention(Directions& result) {
  const double dot = result.V.col(0).dot(result.mean_difference);
  if (dot < 0.0) result.V.col(0) = -result.V.col(0);
  if (dot == 0.0) make_largest_component_positive(result.V.col(0));
  for (Eigen::Index c = 1; c < result.V.cols(); ++c) make_largest_component_positive(result.V.col(c));
  const double mean_norm = result.mean_difference.norm();
  result.cos_pc1_mean_difference = mean_norm > 0.0 ? std::abs(dot) / mean_norm : 0.0;
}

// sigma, V and the rest from the top eigenpairs (values descending, vectors D x count) of the
// covariance X_c' X_c: the ending of the covariance and matrix-free routes.
// V's leading `rank` columns hold the directions found: orthonormalises them, completes V to k
// orthonormal columns (zero singular values past the rank) and sets the ratios and signs.
void finish_directions(Eigen::Index rank, Eigen::Index k, double total, Directions& result) {
  rank = orthonormalize_leading_columns(result.V, rank);
  result.singular_values.tail(k - rank).setZero();
  complete_orthonormal_basis(result.V, rank);
  result.rank = static_cast<int>(rank);
  if (rank < k) result.next_singular_value = 0.0;
  if (rank == 0) {
    result.relative_gap = 0.0;
  } else if (rank < k) {
    result.relative_gap = 1.0;
  } else {
    const double last = result.singular_values(k - 1);
    result.relative_gap = std::clamp((last - result.next_singular_value) / last, 0.0, 1.0);
  }
  result.explained_variance_ratio =
      total > 0.0 ? Eigen::VectorXd(result.singular_values.array().square() / total) : Eigen::VectorXd::Zero(k);
  apply_sign_convention(result);
}

// sigma_{k+1} from the (k+1)-th eigenvalue: 0 where it is at or below the rank threshold.
double next_singular_value(double next_value, double tolerance) {
  return next_value > tolerance ? std::sqrt(next_value) : 0.0;
}

void finish_from_covariance(const Eigen::VectorXd& values, const Eigen::MatrixXd& vectors, double next_value, Eigen::Index k,
                            double total, double tolerance, PcaMethod method, Directions& result) {
  const Eigen::Index dim = result.mean_difference.size();
  Eigen::Index rank = 0;
  while (total > 0.0 && rank < values.size() && values(rank) > tolerance) ++rank;
  result.singular_values = Eigen::VectorXd::Zero(k);
  for (Eigen::Index i = 0; i < rank; ++i) result.singular_values(i) = std::sqrt(std::max(values(i), 0.0));
  result.V.resize(dim, k);
  if (rank > 0) result.V.leftCols(rank) = vectors.leftCols(rank);
  result.method = method;
  result.next_singular_value = next_singular_value(next_value, tolerance);
  finish_directions(rank, k, total, result);
}

double rank_tolerance(Eigen::Index rows, double total, const DirectionsOptions& options) {
  return std::max(8.0 * static_cast<double>(rows) * std::numeric_limits<double>::epsilon() * total,
                  options.noise_floor * options.noise_floor);
}

// More rows than columns: the D x D covariance X_c' X_c, accumulated over blocks of rows converted
// to double (so that no double copy of all P x D values is needed), cost ~ P D^2 / 2.
Directions covariance_directions(const kernels::FloatRows& x_rows, const DirectionsOptions& options, Workspace& ws) {
  constexpr Eigen::Index kBlockRows = 128;
  const Eigen::Index rows = x_rows.rows, dim = x_rows.cols, k = options.k;
  Directions result;
  result.mean_difference.setZero(dim);
  kernels::row_mean(x_rows, result.mean_difference.data());
  Eigen::Map<Eigen::MatrixXd> block(grow(ws.converted, static_cast<std::size_t>(kBlockRows * dim)), kBlockRows, dim);
  ws.gram.setZero(dim, dim);
  for (Eigen::Index r0 = 0; r0 < rows; r0 += kBlockRows) {
    const Eigen::Index count = std::min(kBlockRows, rows - r0);
    for (Eigen::Index i = 0; i < count; ++i) {
      block.row(i) = Eigen::Map<const Eigen::RowVectorXf>(x_rows.row(r0 + i), dim).cast<double>();
      if (options.center) block.row(i) -= result.mean_difference.transpose();
    }
    ws.gram.selfadjointView<Eigen::Lower>().rankUpdate(block.topRows(count).transpose());
  }
  const double total = ws.gram.trace();
  if (!std::isfinite(total)) throw std::invalid_argument("top_directions: input is not finite");
  const double tolerance = rank_tolerance(rows, total, options);
  const TopEigenpairs top = top_eigenpairs(ws.gram, k, tolerance);
  finish_from_covariance(top.values, top.vectors, top.next_value, k, total, tolerance, PcaMethod::covariance, result);
  return result;
}

// The matrix-free route; false (result untouched but for the mean) where the Krylov method did
// not converge, and the caller takes the Gram route.
bool krylov_directions(const kernels::FloatRows& x_rows, const DirectionsOptions& options, Directions& result) {
  const Eigen::Index rows = x_rows.rows, k = options.k;
  Eigen::VectorXd& mean = result.mean_difference;
  kernels::row_mean(x_rows, mean.data());
  const double* centre = options.center ? mean.data() : nullptr;
  const double total = kernels::centred_squared_norm(x_rows, centre);  // ||X_c||_F^2
  if (!std::isfinite(total)) throw std::invalid_argument("top_directions: input is not finite");
  // The Gram route's threshold: the trace of X X' is that of X' X.
  const double tolerance = rank_tolerance(rows, total, options);
  const bool hint = !options.center && mean.squaredNorm() > 0.0;
  // Give up where the explicit route is cheaper: it costs ~ min(P, D) P D / 2 multiply-adds at GEMM
  // speed plus its own Lanczos iterations, about min(P, D) products (measured on the synthetic
  // dumps of bench/scaling.py, whose noise-dominated PC2 and PC3 need ~200 products at P = 1000).
  const int budget = options.route == DirectionsOptions::Route::krylov
                         ? kMaxKrylovProducts
                         : static_cast<int>(std::clamp<Eigen::Index>(std::min(rows, x_rows.cols) / 2, 24, kMaxKrylovProducts));
  // The loss certificate (DirectionsOptions::loss_check): asked only where the gap is flat.
  KrylovCertificate certify;
  if (options.loss_check)
    certify = [&](const KrylovEigenpairs& candidate_pairs) {
      Directions candidate;
      candidate.mean_difference = mean;
      finish_from_covariance(candidate_pairs.values, candidate_pairs.vectors, candidate_pairs.next_value, k, total, tolerance,
                             PcaMethod::krylov, candidate);
      if (!has_flat_gap(candidate, rows)) return 0.0;
      const double separation =
          candidate_pairs.values(candidate_pairs.values.size() - 1) - candidate_pairs.next_value - candidate_pairs.next_residual;
      // No separation yet: the next Ritz pair's residual is not below the gap; tighten tenfold.
      if (!(separation > 0.0)) return 10.0;
      return options.loss_check(candidate, candidate_pairs.residual_norm, separation);
    };
  const KrylovEigenpairs top =
      top_covariance_eigenpairs(x_rows, centre, k, hint ? mean.data() : nullptr, tolerance, budget, certify ? &certify : nullptr);
  if (!top.converged || !top.values.allFinite() || !top.vectors.allFinite()) return false;
  finish_from_covariance(top.values, top.vectors, top.next_value, k, total, tolerance, PcaMethod::krylov, result);
  return true;
}

}  // namespace

double flat_gap_threshold(Eigen::Index rows) { return rows > 0 ? 1.0 / std::sqrt(static_cast<double>(rows)) : 1.0; }

bool has_flat_gap(const Directions& directions, Eigen::Index rows) {
  return directions.rank >= 1 && directions.relative_gap < flat_gap_threshold(rows);
}

const char* pca_method_name(PcaMethod method) {
  switch (method) {
    case PcaMethod::gram: return "gram";
    case PcaMethod::covariance: return "covariance";
    case PcaMethod::krylov: return "krylov";
  }
  return "?";
}

Directions top_directions(const FloatRowTable& d, const DirectionsOptions& options) {
  const Eigen::Index rows = static_cast<Eigen::Index>(d.rows.size()), dim = d.cols, k = options.k;
  if (k < 1 || k > dim)
    throw std::invalid_argument("top_directions: need 1 <= k <= number of columns (k = " + std::to_string(k) +
                                ", columns = " + std::to_string(dim) + ")");
  const bool krylov = options.route == DirectionsOptions::Route::krylov ||
                      (options.route == DirectionsOptions::Route::by_size && rows > kKrylovRows);
  if (krylov && rows > 0) {
    Directions result;
    result.mean_difference.setZero(dim);
    if (krylov_directions(kernels::float_rows(d), options, result)) return result;
  }
  Workspace& ws = thread_workspace();
  if (options.route == DirectionsOptions::Route::covariance ||
      (rows > dim && rows > kMaxTallGramRows && options.route != DirectionsOptions::Route::gram))
    return covariance_directions(kernels::float_rows(d), options, ws);
  const kernels::FloatRows x_rows = kernels::float_rows(d);
  Directions result;
  Eigen::VectorXd& mean = result.mean_difference;
  mean.setZero(dim);

  // The Gram matrix of the (centred) data, in double (its lower triangle).
  ws.gram.resize(rows, rows);
  if (options.center) kernels::row_mean(x_rows, mean.data());
  kernels::gram_lower(x_rows, options.center ? mean.data() : nullptr, ws.gram.data(), rows, ws.converted);
  const double total = ws.gram.trace();  // ||X||_F^2
  if (!std::isfinite(total)) throw std::invalid_argument("top_directions: input is not finite");

  const Eigen::Index pairs = std::min(k, rows);
  const double tolerance = std::max(8.0 * static_cast<double>(rows) * std::numeric_limits<double>::epsilon() * total,
                                    options.noise_floor * options.noise_floor);
  const TopEigenpairs top = top_eigenpairs(ws.gram, k, tolerance);
  const Eigen::VectorXd& top_values = top.values;    // descending
  const Eigen::MatrixXd& top_vectors = top.vectors;
  Eigen::Index rank = 0;
  while (total > 0.0 && rank < pairs && top_values(rank) > tolerance) ++rank;
  result.singular_values = Eigen::VectorXd::Zero(k);
  for (Eigen::Index i = 0; i < rank; ++i) result.singular_values(i) = std::sqrt(std::max(top_values(i), 0.0));

  // V = X' U / sigma; the uncentred mean rides along as one more column.
  const bool mean_column = !options.center && rows > 0;
  Eigen::MatrixXd weights(rows, rank + (mean_column ? 1 : 0));
  weights.leftCols(rank) = top_vectors.leftCols(rank) * result.singular_values.head(rank).cwiseInverse().asDiagonal();
  if (mean_column) weights.col(rank).setConstant(1.0 / static_cast<double>(rows));
  Eigen::MatrixXd& product = ws.product;
  product.resize(dim, weights.cols());
  if (weights.cols() > 0) kernels::multiply_transposed(x_rows, weights.data(), weights.cols(), product.data());
  if (mean_column) mean = product.col(rank);
  // X_centred' W = X' W - mean (1' W).
  if (options.center && rank > 0) product.leftCols(rank) -= mean * weights.leftCols(rank).colwise().sum();
  result.V.resize(dim, k);
  if (rank > 0) result.V.leftCols(rank) = product.leftCols(rank);
  result.next_singular_value = next_singular_value(top.next_value, tolerance);
  finish_directions(rank, k, total, result);
  return result;
}

}  // namespace wam::pca
