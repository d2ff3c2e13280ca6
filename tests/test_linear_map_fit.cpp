// The least-squares latent map of `dynamics` (analysis/linear_map_fit.hpp): exact on noiseless data,
// the ridge solution equal to the closed form (X'X + lambda I)^-1 X'Y, the leave-one-out R^2 equal to
// refitting without each sample in turn, underdetermined samples flagged, bad arguments refused.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "analysis/linear_map_fit.hpp"

namespace {

Eigen::MatrixXd gaussian(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = normal(rng);
  return m;
}

double centred_r2(const Eigen::MatrixXd& Y, double ss_res) { return 1.0 - ss_res / (Y.rowwise() - Y.colwise().mean()).squaredNorm(); }

}  // namespace

TEST_CASE("linear_map_fit: a noiseless map is recovered exactly, R^2 = 1", "[linear_map_fit]") {
  std::mt19937_64 rng(1);
  for (const Eigen::Index k : {1, 3, 8}) {
    const Eigen::MatrixXd M = gaussian(k, k, rng), X = gaussian(5 * k + 3, k, rng);
    const auto fit = wam::analysis::fit_linear_map(X, X * M.transpose());
    CHECK((fit.A - M).norm() <= 1e-12 * M.norm());
    CHECK(fit.r2 == Approx(1.0).margin(1e-12));
    CHECK(fit.r2_loo == Approx(1.0).margin(1e-12));
    CHECK(fit.residual <= 1e-12);
    CHECK(fit.rank == k);
    CHECK_FALSE(fit.underdetermined);
  }
}

TEST_CASE("linear_map_fit: ridge and leave-one-out equal their definitions", "[linear_map_fit]") {
  std::mt19937_64 rng(2);
  for (const double ridge : {0.0, 0.05, 1.0}) {
    const Eigen::Index n = 14, k = 4;
    const Eigen::MatrixXd X = gaussian(n, k, rng), Y = X * gaussian(k, k, rng).transpose() + 0.3 * gaussian(n, k, rng);
    const auto fit = wam::analysis::fit_linear_map(X, Y, ridge);
    const auto solve = [&](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
      const double lambda = ridge * x.squaredNorm() / static_cast<double>(k);  // the same lambda rule, on the rows given
      return Eigen::MatrixXd((x.transpose() * x + lambda * Eigen::MatrixXd::Identity(k, k)).ldlt().solve(x.transpose() * y).transpose());
    };
    CHECK((fit.A - solve(X, Y)).norm() <= 1e-10 * fit.A.norm());
    CHECK(fit.r2 == Approx(centred_r2(Y, (Y - X * fit.A.transpose()).squaredNorm())).epsilon(1e-12));
    CHECK(fit.residual == Approx((Y - X * fit.A.transpose()).norm() / Y.norm()).epsilon(1e-12));
    if (ridge == 0.0) {
      // Plain least squares: the hat-matrix shortcut is exactly refitting without sample i.
      double press = 0.0;
      for (Eigen::Index i = 0; i < n; ++i) {
        Eigen::MatrixXd x(n - 1, k), y(n - 1, k);
        for (Eigen::Index j = 0, r = 0; j < n; ++j)
          if (j != i) x.row(r) = X.row(j), y.row(r++) = Y.row(j);
        press += (Y.row(i) - X.row(i) * solve(x, y).transpose()).squaredNorm();
      }
      CHECK(fit.r2_loo == Approx(centred_r2(Y, press)).epsilon(1e-10));
    }
    CHECK(fit.r2_loo < fit.r2);
  }
}

TEST_CASE("linear_map_fit: the ridge's leave-one-out uses the ridge's hat matrix", "[linear_map_fit]") {
  // With lambda fixed (the rule scales it by tr(X'X), which changes when a row is left out), the
  // shortcut e_i / (1 - h_ii) with h = X (X'X + lambda I)^-1 X' is exact: check h against that formula.
  std::mt19937_64 rng(3);
  const Eigen::Index n = 9, k = 3;
  const double ridge = 0.2;
  const Eigen::MatrixXd X = gaussian(n, k, rng), Y = gaussian(n, 2, rng);
  const auto fit = wam::analysis::fit_linear_map(X, Y, ridge);
  const double lambda = ridge * X.squaredNorm() / static_cast<double>(k);
  const Eigen::MatrixXd H = X * (X.transpose() * X + lambda * Eigen::MatrixXd::Identity(k, k)).inverse() * X.transpose();
  const Eigen::MatrixXd E = Y - X * fit.A.transpose();
  double press = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) press += E.row(i).squaredNorm() / ((1 - H(i, i)) * (1 - H(i, i)));
  CHECK(fit.r2_loo == Approx(centred_r2(Y, press)).epsilon(1e-10));
}

TEST_CASE("linear_map_fit: samples spanning fewer than k directions are underdetermined without a ridge", "[linear_map_fit]") {
  std::mt19937_64 rng(4);
  const Eigen::MatrixXd few = gaussian(3, 5, rng);
  const auto fit = wam::analysis::fit_linear_map(few, gaussian(3, 5, rng));
  CHECK(fit.underdetermined);
  CHECK(fit.rank == 3);
  CHECK(std::isinf(fit.r2_loo));  // every sample alone fixes a direction
  Eigen::MatrixXd collinear = gaussian(20, 4, rng);
  collinear.col(3) = 2.0 * collinear.col(0) - collinear.col(1);
  CHECK(wam::analysis::fit_linear_map(collinear, gaussian(20, 4, rng)).underdetermined);
  const auto ridged = wam::analysis::fit_linear_map(collinear, gaussian(20, 4, rng), 0.1);
  CHECK_FALSE(ridged.underdetermined);
  CHECK(ridged.rank == 3);
  CHECK(ridged.A.allFinite());
}

TEST_CASE("linear_map_fit: bad arguments are refused", "[linear_map_fit]") {
  const Eigen::MatrixXd X = Eigen::MatrixXd::Ones(4, 2);
  CHECK_THROWS_AS(wam::analysis::fit_linear_map(X, Eigen::MatrixXd::Ones(3, 2)), std::invalid_argument);
  CHECK_THROWS_AS(wam::analysis::fit_linear_map(Eigen::MatrixXd(0, 2), Eigen::MatrixXd(0, 2)), std::invalid_argument);
  CHECK_THROWS_AS(wam::analysis::fit_linear_map(X, X, -1.0), std::invalid_argument);
  CHECK_THROWS_AS(wam::analysis::fit_linear_map(X, X, std::nan("")), std::invalid_argument);
}
