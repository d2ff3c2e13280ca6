#include "pca/projection.hpp"

#include <stdexcept>
#include <string>

#include "pca/small_matrix_kernels.hpp"

namespace wam::pca {

void project_rows(const Eigen::Ref<const RowMajorMatrixXf>& x, const Eigen::Ref<const Eigen::MatrixXd>& V,
                  Eigen::Ref<Eigen::MatrixXd> out) {
  if (V.rows() != x.cols() || out.rows() != x.rows() || out.cols() != V.cols())
    throw std::invalid_argument("project_rows: shapes do not match (" + std::to_string(x.rows()) + " x " +
                                std::to_string(x.cols()) + " rows, " + std::to_string(V.rows()) + " x " +
                                std::to_string(V.cols()) + " directions)");
  const FloatRowTable rows = FloatRowTable::of(x);
  kernels::multiply(kernels::float_rows(rows), V.data(), V.outerStride(), V.cols(), out.data(), out.outerStride());
}

}  // namespace wam::pca
