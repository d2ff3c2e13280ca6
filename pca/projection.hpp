#pragma once
// Coordinates of float rows on a few double directions, accumulated in double: out = X V, with the
// float rows read as they are (no double copy of X).
#include <Eigen/Dense>

#include "wamsep/matrix_types.hpp"

namespace wam::pca {

// out (X.rows x V.cols) = X V; out may be a block of a larger column-major matrix.
void project_rows(const Eigen::Ref<const RowMajorMatrixXf>& x, const Eigen::Ref<const Eigen::MatrixXd>& V,
                  Eigen::Ref<Eigen::MatrixXd> out);

}  // namespace wam::pca
