#pragma once
// The scaling of the projected k-D points before the SVM (--scale), as a transform fitted on some
// points and applied to others: the held-out loss fits it on the training points only.
#include <Eigen/Dense>
#include <vector>

#include "wamsep/separability_metric.hpp"

namespace wam::analysis {

struct PointTransform {
  Eigen::RowVectorXd centre;   // subtracted first (zero for `none`)
  Eigen::RowVectorXd divisor;  // then each column divided by this (ones for `none`)
  double scale = 1.0;          // the RMS divisor for `rms` (1 otherwise): the point_scale column
};

// Fitted on the rows of `points` listed in `rows` (all rows when empty).
PointTransform fit_point_transform(const Eigen::MatrixXd& points, PointScaling scaling, const std::vector<int>& rows = {});
void apply_point_transform(const PointTransform& transform, Eigen::MatrixXd& points);

}  // namespace wam::analysis
