#include "wamsep/separability_metric.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "analysis/chance_level.hpp"
#include "analysis/point_scaling.hpp"
#include "wamsep/error.hpp"
#include "pca/projection.hpp"
#include "pca/small_matrix_kernels.hpp"

namespace wam::analysis {

PointScaling parse_point_scaling(const std::string& text) {
  if (text == "rms") return PointScaling::rms;
  if (text == "none") return PointScaling::none;
  if (text == "standardize") return PointScaling::standardize;
  throw ParameterError(Parameter::metric_scaling,
                       fmt::format("'{}' is not a scaling; expected rms (default), standardize or none", text));
}

void check_metric_options(const MetricOptions& options) {
  if (!(options.svm.C > 0) || !(options.svm.C <= svm::kMaxExactC))  // also refuses NaN and inf
    throw ParameterError(Parameter::metric_C, fmt::format("expected a number in (0, {:g}] (where the SVM solver is exact), got {:g}",
                                                          svm::kMaxExactC, options.svm.C));
  if (options.pca.k < 1 || options.pca.k > kMaxComponents)
    throw ParameterError(Parameter::metric_components, fmt::format("expected 1 to {}, got {}", kMaxComponents, options.pca.k));
  if (!(options.svm.tolerance > 0) || !(options.svm.tolerance <= kMaxSvmTolerance))
    throw ParameterError(Parameter::metric_tolerance,
                         fmt::format("expected a number in (0, {}], got {}", kMaxSvmTolerance, options.svm.tolerance));
  if (options.svm.max_iterations < 1)
    throw ParameterError(Parameter::metric_max_iterations, fmt::format("expected at least 1, got {}", options.svm.max_iterations));
  if (options.chance.permutations < 0 || options.chance.permutations > kMaxPermutations)
    throw ParameterError(Parameter::metric_permutations,
                         fmt::format("expected 0 to {}, got {}", kMaxPermutations, options.chance.permutations));
  if (options.chance.cv_folds < 0 || options.chance.cv_folds == 1 || options.chance.cv_folds > kMaxCvFolds)
    throw ParameterError(Parameter::metric_cv_folds,
                         fmt::format("expected 0 (off) or 2 to {} folds, got {}", kMaxCvFolds, options.chance.cv_folds));
  switch (options.scaling) {
    case PointScaling::none:
    case PointScaling::rms:
    case PointScaling::standardize: return;
  }
  throw ParameterError(Parameter::metric_scaling,
                       fmt::format("{} is not a PointScaling; expected none, rms or standardize", static_cast<int>(options.scaling)));
}

const char* point_scaling_name(PointScaling scaling) {
  switch (scaling) {
    case PointScaling::none: return "none";
    case PointScaling::rms: return "rms";
    case PointScaling::standardize: return "standardize";
  }
  return "?";
}

using RowMatrixXf = pca::RowMajorMatrixXf;

void contrastive_rows(const PooledSlab& set, std::int64_t dim, float* differences) {
  const Eigen::Map<const RowMatrixXf> pos(set.pos, set.n_pos, dim), neg(set.neg, set.n_neg, dim);
  Eigen::Map<RowMatrixXf> rows(differences, static_cast<Eigen::Index>(set.pairs->size()), dim);
  Eigen::Index row = 0;
  for (const auto& [p, n] : *set.pairs) rows.row(row++) = pos.row(p) - neg.row(n);
}

namespace {

// Every point of the pooled row, each set's pos then each set's neg (the labels' order).
RowPoints row_points(const std::vector<PooledSlab>& sets, std::int64_t dim) {
  RowPoints row;
  row.dim = dim;
  row.sets.resize(sets.size());
  for (int side = 0; side < 2; ++side)
    for (std::size_t s = 0; s < sets.size(); ++s) {
      const std::int64_t count = side == 0 ? sets[s].n_pos : sets[s].n_neg;
      const float* first = side == 0 ? sets[s].pos : sets[s].neg;
      auto& indices = side == 0 ? row.sets[s].pos : row.sets[s].neg;
      for (std::int64_t i = 0; i < count; ++i) {
        indices.push_back(static_cast<int>(row.rows.size()));
        row.rows.push_back(first + i * dim);
        row.labels.push_back(side == 0 ? 1 : -1);
      }
    }
  for (std::size_t s = 0; s < sets.size(); ++s)
    for (const auto& [p, n] : *sets[s].pairs) {
      row.sets[s].pairs.emplace_back(static_cast<int>(p), static_cast<int>(n));
      row.pairs.emplace_back(row.sets[s].pos[static_cast<std::size_t>(p)], row.sets[s].neg[static_cast<std::size_t>(n)]);
    }
  row.squared_norms.reserve(row.rows.size());
  for (const float* x : row.rows) row.squared_norms.push_back(pca::kernels::squared_norm(x, dim));  // vectorised: Eigen's float->double cast is not
  return row;
}

// The projected, scaled points of a row on directions V and the SVM on them.
struct FittedRow {
  Eigen::MatrixXd projected;  // as given to the SVM: every set's pos, then every set's neg (the labels' order)
  PointTransform transform;
  svm::SvmResult svm;
};

FittedRow fit_row(const std::vector<PooledSlab>& sets, std::int64_t dim, const Eigen::Ref<const Eigen::MatrixXd>& V,
                  const Eigen::VectorXd& y, const MetricOptions& options) {
  FittedRow fit;
  // Projections in double.
  fit.projected.resize(y.size(), V.cols());
  std::int64_t point_row = 0;
  for (int side = 0; side < 2; ++side)
    for (const auto& set : sets) {
      const std::int64_t n = side == 0 ? set.n_pos : set.n_neg;
      const Eigen::Map<const RowMatrixXf> points(side == 0 ? set.pos : set.neg, n, dim);
      if (V.cols() > 0) pca::project_rows(points, V, fit.projected.middleRows(point_row, n));
      point_row += n;
    }
  if (!fit.projected.allFinite()) return fit;
  fit.transform = fit_point_transform(fit.projected, options.scaling);
  apply_point_transform(fit.transform, fit.projected);
  fit.svm = svm::train_linear_svm(fit.projected, y, options.svm);
  return fit;
}

// What a point can move in D dimensions, the factor of loss_change_bound: rms, the RMS distance of
// the points to their centroid, sqrt(mean |x_i|^2 - |mean x|^2); none, their mean norm.
double point_spread(const RowPoints& row, PointScaling scaling) {
  const auto n = static_cast<double>(row.rows.size());
  if (row.rows.empty()) return 0.0;
  if (scaling == PointScaling::none) {
    double sum = 0.0;
    for (double s : row.squared_norms) sum += std::sqrt(s);
    return sum / n;
  }
  Eigen::VectorXd centroid = Eigen::VectorXd::Zero(row.dim);
  double squared = 0.0;
  for (std::size_t i = 0; i < row.rows.size(); ++i) {
    centroid += Eigen::Map<const Eigen::VectorXf>(row.rows[i], row.dim).cast<double>();
    squared += row.squared_norms[i];
  }
  centroid /= n;
  return std::sqrt(std::max(squared / n - centroid.squaredNorm(), 0.0));
}

// docs/method.md, "Flat spectra": the directions V are within eps = sqrt(2) ||R||_F / delta of an
// orthonormal basis of the exact top-k subspace (Davis-Kahan's sin-theta theorem, residual form),
// so each centred projected point moves by at most eps |x_i - centroid|; after the rms scaling the
// points move by at most 2 eps rho / s on average (s the scale), and the mean hinge loss at the
// SVM's (w, b) by at most |w| times that (the hinge is 1-Lipschitz). none: eps mean |x_i|.
double loss_change_bound(const FittedRow& fit, PointScaling scaling, double spread, double residual_norm, double separation) {
  const double eps = std::sqrt(2.0) * residual_norm / separation;
  double moved = eps * spread;
  if (scaling == PointScaling::rms) {
    if (!(fit.transform.scale > 0.0)) return 0.0;  // every point at the centroid: nothing to separate, nothing moves
    moved = 2.0 * moved / fit.transform.scale;
  }
  return fit.svm.w.norm() * moved;
}

}  // namespace

MetricResult measure_separability(const std::vector<PooledSlab>& sets, std::int64_t dim, const MetricOptions& options,
                                  MetricWorkspace& workspace, std::uint64_t set_key) {
  check_metric_options(options);
  MetricResult result;
  for (const auto& set : sets) {
    result.n_pairs += static_cast<std::int64_t>(set.pairs->size());
    result.n_pos += set.n_pos;
    result.n_neg += set.n_neg;
  }
  const std::int64_t n_points = result.n_pos + result.n_neg;
  pca::FloatRowTable differences{{}, static_cast<Eigen::Index>(dim)};
  differences.rows.reserve(static_cast<std::size_t>(result.n_pairs));
  std::int64_t missing = 0;  // rows to compute here: the sets that bring none
  for (const auto& set : sets)
    if (!set.differences) missing += static_cast<std::int64_t>(set.pairs->size());
  workspace.differences.resize(static_cast<std::size_t>(missing * dim));
  float* computed = workspace.differences.data();
  for (const auto& set : sets) {
    const auto count = static_cast<Eigen::Index>(set.pairs->size());
    if (set.differences) {
      differences.append(set.differences, count);
    } else {
      contrastive_rows(set, dim, computed);
      differences.append(computed, count);
      computed += count * dim;
    }
  }
  const RowPoints row = row_points(sets, dim);
  result.labels = row.labels;

  Eigen::VectorXd y(n_points);
  for (std::int64_t i = 0; i < n_points; ++i) y[i] = result.labels[static_cast<std::size_t>(i)];
  pca::DirectionsOptions pca_options = options.pca;
  pca_options.k = static_cast<int>(std::min<std::int64_t>(pca_options.k, dim));
  pca_options.noise_floor = row.noise_floor(row.pairs);
  double spread = -1.0;  // the points' spread in D dimensions (loss_change_bound), once
  if (options.scaling != PointScaling::standardize)
    pca_options.loss_check = [&](const pca::Directions& candidate, double residual_norm, double separation) {
      const FittedRow fit = fit_row(sets, dim, candidate.V.leftCols(candidate.rank), y, options);
      if (!fit.projected.allFinite()) return 0.0;  // the final fit below says so
      if (spread < 0.0) spread = point_spread(row, options.scaling);
      return loss_change_bound(fit, options.scaling, spread, residual_norm, separation) / kFlatLossTolerance;
    };
  pca::Directions directions;
  try {
    directions = pca::top_directions(differences, pca_options);
  } catch (const std::invalid_argument&) {
    for (const float* d : differences.rows)
      if (!Eigen::Map<const Eigen::ArrayXf>(d, dim).allFinite()) throw NonFiniteInput("non-finite contrastive direction");
    throw;
  }
  result.explained_variance_ratio = directions.explained_variance_ratio;
  result.cos_pc1_mean_difference = directions.cos_pc1_mean_difference;
  result.pca_rank = directions.rank;
  result.pca_method = directions.method;
  result.pca_gap = directions.relative_gap;
  result.pca_gap_flat = pca::has_flat_gap(directions, static_cast<Eigen::Index>(differences.rows.size()));
  // Only the numerically real directions: a completion of a rank-deficient set is arbitrary.
  result.components = directions.rank;
  FittedRow fit = fit_row(sets, dim, directions.V.leftCols(directions.rank), y, options);
  Eigen::MatrixXd& projected = fit.projected;
  // The squared norms also catch a non-finite value that no real direction sees (rank 0).
  const bool finite = std::all_of(row.squared_norms.begin(), row.squared_norms.end(), [](double v) { return std::isfinite(v); });
  if (!projected.allFinite() || !finite) throw NonFiniteInput("non-finite projected point");
  result.scale = fit.transform.scale;
  result.svm = std::move(fit.svm);
  fill_chance_level(row, projected, options, set_key, result);
  fill_held_out_loss(row, differences, options, set_key, result);
  // The clean samples (every x-), each with its pair where every sample serves in at most one (the
  // flips then swap it with its x+, as the hinge's sign-flip null does).
  std::vector<const float*> clean;
  std::vector<int> clean_pair;
  std::vector<int> pair_of_point(row.rows.size(), -1);
  if (row.paired())
    for (std::size_t k = 0; k < row.pairs.size(); ++k) pair_of_point[static_cast<std::size_t>(row.pairs[k].second)] = static_cast<int>(k);
  for (std::size_t i = 0; i < row.rows.size(); ++i)
    if (row.labels[i] < 0) clean.push_back(row.rows[i]), clean_pair.push_back(pair_of_point[i]);
  result.contrast =
      paired_contrast(differences.rows, clean, clean_pair, dim, options.chance.seed, set_key, options.chance.contrast_flips);
  if (sets.size() == 2) {
    const auto first = static_cast<std::ptrdiff_t>(sets[0].pairs->size());
    const std::vector<const float*> a(differences.rows.begin(), differences.rows.begin() + first),
        b(differences.rows.begin() + first, differences.rows.end());
    result.transfers.push_back(contrast_transfer(a, b, dim, options.chance.seed, set_key, kTransferStreamBase, options.chance.contrast_flips));
    result.transfers.push_back(
        contrast_transfer(b, a, dim, options.chance.seed, set_key, kTransferStreamBase + (std::uint64_t{1} << 39), options.chance.contrast_flips));
  }
  result.points = projected.cast<float>();
  return result;
}

}  // namespace wam::analysis
