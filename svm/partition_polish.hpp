#pragma once
// Internal to svm/: the exact KKT polish on a partition of the points (polish_on_partition in
// scaled_problem.hpp), one template for the fixed sizes of the fast path (small_solver.cpp,
// n = 2 to 4: no allocation) and the dynamic size of the general path (kkt_polish.cpp).
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <vector>

#include "svm/scaled_problem.hpp"

namespace wam::svm::detail {

// The eigen-decomposition G = V diag(lambda) V' split into the range of Z_M' (the constrained
// directions: lambda above 1e-11 of the largest) and its complement (the free directions), with
// PF, the free directions without their bias row. Dynamic sizes take blocks of V; fixed sizes
// keep every matrix fixed-size: all of V with 1 / lambda zero off the range, and `free` as V with
// the range's columns zeroed. Each form keeps its path's arithmetic (and so its outputs) as it was.
template <int kN, bool kFixed = kN != Eigen::Dynamic>
struct Subspaces;

template <int kN>
struct Subspaces<kN, true> {
  using Vec = Eigen::Matrix<double, kN, 1>;
  using Mat = Eigen::Matrix<double, kN, kN>;
  Subspaces(const Mat& V, const Vec& lambda, double threshold, int d)
      : range(V), inv_lambda(Vec::Zero()), free(V) {
    for (int k = 0; k < kN; ++k) {
      if (lambda[k] > threshold && lambda[k] > 0.0) {
        inv_lambda[k] = 1.0 / lambda[k];
        free.col(k).setZero();
        ++rank;
      }
    }
    PF = free;
    PF.row(d).setZero();
  }
  const Mat& range;
  Vec inv_lambda;
  Mat free, PF;
  int rank = 0;
};

template <int kN>
struct Subspaces<kN, false> {
  Subspaces(const Eigen::MatrixXd& V, const Eigen::VectorXd& lambda, double threshold, int d)
      : rank(count(lambda, threshold)), range(V.rightCols(rank)),
        inv_lambda(1.0 / lambda.tail(rank).array()), free(V.leftCols(V.cols() - rank)),
        PF(free.topRows(d)) {}
  static int count(const Eigen::VectorXd& lambda, double threshold) {
    int rank = 0;
    for (Eigen::Index k = 0; k < lambda.size(); ++k) rank += lambda[k] > threshold && lambda[k] > 0.0;
    return rank;
  }
  using Columns = Eigen::Block<const Eigen::MatrixXd, Eigen::Dynamic, Eigen::Dynamic, true>;
  int rank;
  Columns range;
  Eigen::ArrayXd inv_lambda;
  Columns free;
  Eigen::MatrixXd PF;
};

// On the partition `zone` of the rows z_i of Z (N x n; n = kN where kN is not Eigen::Dynamic):
// Z_M theta = 1 on the margin set M, stationarity with alpha = c on the inside set, minimum-norm
// corrections from theta where the partition leaves freedom. margins[i] = z_i' theta. Writes the
// candidate to theta_out and its N multipliers (clipped to [0, c]) to alpha; false when the
// linear algebra breaks down (non-finite).
template <int kN, class Margins>
bool polish_partition(const Eigen::MatrixXd& Z, double c, const Eigen::Matrix<double, kN, 1>& theta,
                      const Margins& margins, const std::vector<signed char>& zone,
                      Eigen::Matrix<double, kN, 1>& theta_out, double* alpha) {
  using Vec = Eigen::Matrix<double, kN, 1>;
  using Mat = Eigen::Matrix<double, kN, kN>;
  constexpr bool kFixed = kN != Eigen::Dynamic;
  const int N = static_cast<int>(Z.rows()), n = static_cast<int>(Z.cols()), d = n - 1;
  // g_inside = sum over the inside set of z_i; G, q: normal equations of Z_M delta = 1 - Z_M theta.
  Vec g_inside = Vec::Zero(n), q = Vec::Zero(n);
  Mat G = Mat::Zero(n, n);
  int on_margin = 0;
  for (int i = 0; i < N; ++i) {
    if (zone[i] == kInside) {
      g_inside += Z.row(i).transpose();
    } else if (zone[i] == kOnMargin) {
      ++on_margin;
      const Vec z = Z.row(i).transpose();
      G.template selfadjointView<Eigen::Lower>().rankUpdate(z);
      q += z * (1.0 - margins[i]);
    }
  }
  G = G.template selfadjointView<Eigen::Lower>();
  // The multipliers alpha = c inside, z'u on the margin, 0 outside, clipped to [0, c], where u is
  // the minimum-norm solution of Z_M' u = P theta_out - c g_inside, P = diag(1, .., 1, 0).
  auto finish = [&](auto&& pinv_G) {
    Vec residual = theta_out;
    residual[d] = 0.0;
    residual -= c * g_inside;
    const Vec u = pinv_G(residual);
    bool finite = theta_out.allFinite();
    for (int i = 0; i < N; ++i) {
      double a = zone[i] == kInside ? c : 0.0;
      if (zone[i] == kOnMargin) {
        if constexpr (kFixed) {
          const Vec z = Z.row(i).transpose();
          a = z.dot(u);
        } else {
          a = Z.row(i).dot(u);
        }
      }
      alpha[i] = std::clamp(a, 0.0, c);
      finite = finite && std::isfinite(alpha[i]);
    }
    return finite;
  };
  if (kFixed && on_margin >= n) {
    // Usually G is well conditioned: then its pseudo-inverse is its inverse and a Cholesky
    // factor does what the eigen-decomposition below does, at a fraction of the cost.
    const Eigen::LLT<Mat> llt(G);
    if (llt.info() == Eigen::Success && llt.rcond() > 1e-8) {
      theta_out = theta + llt.solve(q);
      return finish([&](const Vec& r) -> Vec { return llt.solve(r); });
    }
  }
  const Eigen::SelfAdjointEigenSolver<Mat> eig(G);
  const double threshold = 1e-11 * std::max(eig.eigenvalues().maxCoeff(), 0.0);
  const Subspaces<kN> split(eig.eigenvectors(), eig.eigenvalues(), threshold, d);
  const auto& range = split.range;
  const auto& free = split.free;
  auto pinv_G = [&](const Vec& r) -> Vec {
    return range * (split.inv_lambda.array() * (range.transpose() * r).array()).matrix();
  };
  theta_out = theta + pinv_G(q);
  if (split.rank < n) {
    // Stationarity in the free directions: F' (P theta - c g_inside) = 0.
    Vec Ptheta = theta_out;
    Ptheta[d] = 0.0;
    const Mat A = split.PF.transpose() * split.PF;
    const Vec r = free.transpose() * (c * g_inside - Ptheta);
    const Eigen::SelfAdjointEigenSolver<Mat> eigA(A);
    const double thrA = 1e-11 * std::max(eigA.eigenvalues().maxCoeff(), 0.0);
    Vec beta = Vec::Zero(A.rows());
    for (int k = 0; k < A.rows(); ++k) {
      const double l = eigA.eigenvalues()[k];
      if (l > thrA && l > 0.0) {
        beta += eigA.eigenvectors().col(k) * (eigA.eigenvectors().col(k).dot(r) / l);
      }
    }
    theta_out += free * beta;
  }
  return finish(pinv_G);
}

}  // namespace wam::svm::detail
