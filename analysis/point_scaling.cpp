#include "analysis/point_scaling.hpp"

#include <cmath>

namespace wam::analysis {

PointTransform fit_point_transform(const Eigen::MatrixXd& points, PointScaling scaling, const std::vector<int>& rows) {
  const Eigen::Index k = points.cols();
  PointTransform t{Eigen::RowVectorXd::Zero(k), Eigen::RowVectorXd::Ones(k), 1.0};
  const auto n = rows.empty() ? points.rows() : static_cast<Eigen::Index>(rows.size());
  if (scaling == PointScaling::none || n == 0) return t;
  const auto row = [&](Eigen::Index i) { return points.row(rows.empty() ? i : rows[static_cast<std::size_t>(i)]); };
  for (Eigen::Index i = 0; i < n; ++i) t.centre += row(i);
  t.centre /= static_cast<double>(n);
  Eigen::RowVectorXd squares = Eigen::RowVectorXd::Zero(k);
  for (Eigen::Index i = 0; i < n; ++i) squares += (row(i) - t.centre).array().square().matrix();
  constexpr double tiny = 1e-300;
  if (scaling == PointScaling::rms) {
    const double rms = std::sqrt(squares.sum() / static_cast<double>(n));
    if (rms > tiny) t.divisor.setConstant(rms), t.scale = rms;
    return t;
  }
  for (Eigen::Index j = 0; j < k; ++j) {
    const double deviation = std::sqrt(squares[j] / static_cast<double>(n));
    if (deviation > tiny) t.divisor[j] = deviation;
  }
  return t;
}

void apply_point_transform(const PointTransform& transform, Eigen::MatrixXd& points) {
  points.rowwise() -= transform.centre;
  points.array().rowwise() /= transform.divisor.array();
}

}  // namespace wam::analysis
