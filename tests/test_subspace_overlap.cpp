// Fig. 6b's measure (analysis/subspace_overlap.hpp): the top right singular vectors of a map, and the
// mean squared cosine of the principal angles between two spans: 1 for the same span whatever its
// basis, 0 for orthogonal spans, the known value for planted angles, and r / n on average for random
// spans (the chance level the command prints).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "analysis/subspace_overlap.hpp"

namespace {

Eigen::MatrixXd orthonormal(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = normal(rng);
  return Eigen::HouseholderQR<Eigen::MatrixXd>(m).householderQ() * Eigen::MatrixXd::Identity(rows, cols);
}

}  // namespace

using wam::analysis::principal_cosines;
using wam::analysis::subspace_overlap;
using wam::analysis::top_right_singular_vectors;

TEST_CASE("subspace_overlap: the top right singular vectors span the map's dominant input directions", "[subspace_overlap]") {
  std::mt19937_64 rng(5);
  const Eigen::Index k = 6, r = 2;
  const Eigen::MatrixXd U = orthonormal(k, k, rng), W = orthonormal(k, k, rng);
  Eigen::VectorXd s(k);
  s << 9, 7, 1, 0.5, 0.2, 0.1;
  const Eigen::MatrixXd A = U * s.asDiagonal() * W.transpose();
  const Eigen::MatrixXd top = top_right_singular_vectors(A, r);
  CHECK(top.rows() == k);
  CHECK(top.cols() == r);
  CHECK(subspace_overlap(top, W.leftCols(r)) == Approx(1.0).margin(1e-12));
  CHECK(subspace_overlap(top, W.rightCols(r)) == Approx(0.0).margin(1e-12));
  CHECK_THROWS_AS(top_right_singular_vectors(A, 0), std::invalid_argument);
  CHECK_THROWS_AS(top_right_singular_vectors(A, k + 1), std::invalid_argument);
}

TEST_CASE("subspace_overlap: planted principal angles give the mean of their squared cosines", "[subspace_overlap]") {
  std::mt19937_64 rng(6);
  const Eigen::Index n = 7;
  const Eigen::MatrixXd E = orthonormal(n, n, rng);  // a rotated frame
  const double a = 0.3, b = 1.1;
  Eigen::MatrixXd Qa(n, 2), Qb(n, 2);
  Qa << E.col(0), E.col(1);
  Qb << std::cos(a) * E.col(0) + std::sin(a) * E.col(2), std::cos(b) * E.col(1) + std::sin(b) * E.col(3);
  const Eigen::VectorXd cosines = principal_cosines(Qa, Qb);
  CHECK(cosines(0) == Approx(std::cos(a)).epsilon(1e-12));
  CHECK(cosines(1) == Approx(std::cos(b)).epsilon(1e-12));
  CHECK(subspace_overlap(Qa, Qb) == Approx((std::cos(a) * std::cos(a) + std::cos(b) * std::cos(b)) / 2).epsilon(1e-12));
  // The same span in another basis of it: overlap 1, symmetric.
  const Eigen::MatrixXd R = orthonormal(2, 2, rng);
  CHECK(subspace_overlap(Qa, Qa * R) == Approx(1.0).margin(1e-12));
  CHECK(subspace_overlap(Qb, Qa) == Approx(subspace_overlap(Qa, Qb)).epsilon(1e-12));
}

TEST_CASE("subspace_overlap: random r-dim subspaces of R^n overlap by r / n on average", "[subspace_overlap]") {
  std::mt19937_64 rng(7);
  const Eigen::Index n = 12, r = 3;
  double sum = 0.0;
  const int trials = 4000;
  for (int i = 0; i < trials; ++i) sum += subspace_overlap(orthonormal(n, r, rng), orthonormal(n, r, rng));
  // E = r / n = 0.25; its s.d. over 4000 draws is about 0.002.
  CHECK(sum / trials == Approx(static_cast<double>(r) / n).margin(0.01));
}
