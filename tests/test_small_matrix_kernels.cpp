// pca/small_matrix_kernels against a plain double loop: every kernel, centred and not, at shapes
// that leave partial tiles (rows not a multiple of the tile, widths 1-5) and partial lanes (columns
// not a multiple of 8), and the Gram matrix from double copies and from the floats. The kernels' own
// summation order differs from the loop's, so the bound is relative to the sum of |terms| (a few ulps
// of it), not bit-equality.
#include "pca/small_matrix_kernels.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

namespace {

using wam::pca::kernels::FloatRows;

struct RowSet {
  std::vector<float> values;
  std::vector<const float*> table;
  Eigen::Index rows, cols;
  RowSet(Eigen::Index r, Eigen::Index c, unsigned seed) : values(static_cast<std::size_t>(r * c)), rows(r), cols(c) {
    std::mt19937 random(seed);
    std::normal_distribution<float> normal(0.5f, 1.0f);
    for (auto& v : values) v = normal(random);
    for (Eigen::Index i = 0; i < r; ++i) table.push_back(values.data() + i * c);
  }
  FloatRows view() const { return {table.data(), rows, cols}; }
  double at(Eigen::Index i, Eigen::Index j) const { return values[static_cast<std::size_t>(i * cols + j)]; }
};

Eigen::VectorXd column_mean(const RowSet& x) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(x.cols);
  for (Eigen::Index i = 0; i < x.rows; ++i)
    for (Eigen::Index j = 0; j < x.cols; ++j) m[j] += x.at(i, j) / static_cast<double>(x.rows);
  return m;
}

// |a - b| within 1e-12 of the scale (the sum of the terms' magnitudes).
void require_close(double a, double b, double scale) { REQUIRE(std::abs(a - b) <= 1e-12 * std::max(scale, 1.0)); }

}  // namespace

TEST_CASE("small matrix kernels equal a plain double loop at partial tiles and lanes", "[kernels]") {
  for (const auto& [rows, cols] : std::vector<std::pair<Eigen::Index, Eigen::Index>>{{1, 5}, {3, 13}, {7, 37}, {30, 2048}, {61, 2047}, {300, 1800}}) {
    const RowSet x(rows, cols, static_cast<unsigned>(rows * 131 + cols));
    const FloatRows view = x.view();
    const Eigen::VectorXd mean = column_mean(x);
    for (const bool centred : {false, true}) {
      const double* m = centred ? mean.data() : nullptr;
      auto centred_at = [&](Eigen::Index i, Eigen::Index j) { return x.at(i, j) - (centred ? mean[j] : 0.0); };
      Eigen::MatrixXd g = Eigen::MatrixXd::Zero(rows, rows);
      std::vector<double> copy;  // 300 x 1800 is above the copy limit: the float path
      wam::pca::kernels::gram_lower(view, m, g.data(), rows, copy);
      for (Eigen::Index a = 0; a < rows; ++a)
        for (Eigen::Index b = 0; b <= a; ++b) {
          double sum = 0, scale = 0;
          for (Eigen::Index j = 0; j < cols; ++j) sum += centred_at(a, j) * centred_at(b, j), scale += std::abs(centred_at(a, j) * centred_at(b, j));
          require_close(g(a, b), sum, scale);
        }
      Eigen::MatrixXd xc(rows, cols);
      for (Eigen::Index i = 0; i < rows; ++i)
        for (Eigen::Index j = 0; j < cols; ++j) xc(i, j) = centred_at(i, j);
      for (Eigen::Index width = 1; width <= 5; ++width) {
        const Eigen::MatrixXd v = Eigen::MatrixXd::Random(cols, width);
        Eigen::MatrixXd out(cols, width);
        wam::pca::kernels::covariance_product(view, m, v.data(), cols, width, out.data(), cols);
        const Eigen::MatrixXd expected = xc.transpose() * (xc * v);
        const double scale = (xc.cwiseAbs().transpose() * (xc.cwiseAbs() * v.cwiseAbs())).maxCoeff();
        for (Eigen::Index k = 0; k < out.size(); ++k) require_close(out(k), expected(k), scale);
      }
      double total = 0;
      for (Eigen::Index i = 0; i < rows; ++i)
        for (Eigen::Index j = 0; j < cols; ++j) total += centred_at(i, j) * centred_at(i, j);
      require_close(wam::pca::kernels::centred_squared_norm(view, m), total, total);
    }
    Eigen::VectorXd kernel_mean(cols);
    wam::pca::kernels::row_mean(view, kernel_mean.data());
    for (Eigen::Index j = 0; j < cols; ++j) require_close(kernel_mean[j], mean[j], std::abs(mean[j]) + 10.0);
    Eigen::MatrixXd xd(rows, cols);
    for (Eigen::Index i = 0; i < rows; ++i)
      for (Eigen::Index j = 0; j < cols; ++j) xd(i, j) = x.at(i, j);
    for (Eigen::Index width = 1; width <= 5; ++width) {
      const Eigen::MatrixXd w = Eigen::MatrixXd::Random(rows, width), v = Eigen::MatrixXd::Random(cols, width);
      Eigen::MatrixXd xtw(cols, width), xv(rows, width);
      wam::pca::kernels::multiply_transposed(view, w.data(), width, xtw.data());
      wam::pca::kernels::multiply(view, v.data(), cols, width, xv.data(), rows);
      const Eigen::MatrixXd xtw_expected = xd.transpose() * w, xv_expected = xd * v;
      const double scale_t = (xd.cwiseAbs().transpose() * w.cwiseAbs()).maxCoeff(), scale_v = (xd.cwiseAbs() * v.cwiseAbs()).maxCoeff();
      for (Eigen::Index k = 0; k < xtw.size(); ++k) require_close(xtw(k), xtw_expected(k), scale_t);
      for (Eigen::Index k = 0; k < xv.size(); ++k) require_close(xv(k), xv_expected(k), scale_v);
    }
  }
}
