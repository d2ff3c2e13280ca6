#pragma once
// The row-major matrix types of the pca layer: contrastive rows and activation rows are stored one
// sample after another, so their natural layout is row-major.
#include <Eigen/Dense>

namespace wam::pca {

using RowMajorMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace wam::pca
