#include "analysis/separability_metric.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "io/error.hpp"
#include "pca/projection.hpp"

namespace wam::analysis {

PointScaling parse_point_scaling(const std::string& text) {
  if (text == "rms") return PointScaling::rms;
  if (text == "none") return PointScaling::none;
  if (text == "standardize") return PointScaling::standardize;
  throw UsageError(fmt::format("--scale: '{}' is not a scaling; expected rms (default), standardize or none", text));
}

const char* point_scaling_name(PointScaling scaling) {
  switch (scaling) {
    case PointScaling::none: return "none";
    case PointScaling::rms: return "rms";
    case PointScaling::standardize: return "standardize";
  }
  return "?";
}

namespace {

using RowMatrixXf = pca::RowMajorMatrixXf;

// Centres and scales the points in place; returns the divisor used for `rms` (1 otherwise).
double scale_points(Eigen::MatrixXd& points, PointScaling scaling) {
  if (scaling == PointScaling::none || points.rows() == 0) return 1.0;
  const Eigen::RowVectorXd centroid = points.colwise().mean();
  points.rowwise() -= centroid;
  constexpr double tiny = 1e-300;
  if (scaling == PointScaling::rms) {
    const double rms = std::sqrt(points.squaredNorm() / static_cast<double>(points.rows()));
    if (rms > tiny) points /= rms;
    return rms > tiny ? rms : 1.0;
  }
  for (Eigen::Index j = 0; j < points.cols(); ++j) {
    const double deviation = std::sqrt(points.col(j).squaredNorm() / static_cast<double>(points.rows()));
    if (deviation > tiny) points.col(j) /= deviation;
  }
  return 1.0;
}

}  // namespace

void contrastive_rows(const PooledSlab& set, std::int64_t dim, float* differences) {
  const Eigen::Map<const RowMatrixXf> pos(set.pos, set.n_pos, dim), neg(set.neg, set.n_neg, dim);
  Eigen::Map<RowMatrixXf> rows(differences, static_cast<Eigen::Index>(set.pairs->size()), dim);
  Eigen::Index row = 0;
  for (const auto& [p, n] : *set.pairs) rows.row(row++) = pos.row(p) - neg.row(n);
}

MetricResult measure_separability(const std::vector<PooledSlab>& sets, std::int64_t dim, const MetricOptions& options,
                                  MetricWorkspace& workspace) {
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

  std::int64_t point_row = 0;
  result.labels.reserve(static_cast<std::size_t>(n_points));
  for (const auto& set : sets)
    result.labels.insert(result.labels.end(), static_cast<std::size_t>(set.n_pos), std::int8_t{1});
  for (const auto& set : sets)
    result.labels.insert(result.labels.end(), static_cast<std::size_t>(set.n_neg), std::int8_t{-1});

  pca::DirectionsOptions pca_options = options.pca;
  pca_options.k = static_cast<int>(std::min<std::int64_t>(pca_options.k, dim));
  pca::Directions directions;
  try {
    directions = pca::top_directions(differences, pca_options);
  } catch (const std::invalid_argument&) {
    for (const float* row : differences.rows)
      if (!Eigen::Map<const Eigen::ArrayXf>(row, dim).allFinite()) throw NonFiniteInput("non-finite contrastive direction");
    throw;
  }
  result.explained_variance_ratio = directions.explained_variance_ratio;
  result.cos_pc1_mean_difference = directions.cos_pc1_mean_difference;
  result.pca_rank = directions.rank;
  result.components = static_cast<int>(directions.V.cols());

  // Projections in double. Order: every set's pos, then every set's neg (the labels').
  Eigen::MatrixXd projected(n_points, directions.V.cols());
  for (int side = 0; side < 2; ++side)
    for (const auto& set : sets) {
      const std::int64_t n = side == 0 ? set.n_pos : set.n_neg;
      const Eigen::Map<const RowMatrixXf> points(side == 0 ? set.pos : set.neg, n, dim);
      pca::project_rows(points, directions.V, projected.middleRows(point_row, n));
      point_row += n;
    }
  if (!projected.allFinite()) throw NonFiniteInput("non-finite projected point");
  result.scale = scale_points(projected, options.scaling);
  Eigen::VectorXd y(n_points);
  for (std::int64_t i = 0; i < n_points; ++i) y[i] = result.labels[static_cast<std::size_t>(i)];
  result.svm = svm::train_linear_svm(projected, y, options.svm);
  result.points = projected.cast<float>();
  return result;
}

}  // namespace wam::analysis
