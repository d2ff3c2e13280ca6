#include "pca/symmetric_top_eigen.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wam::pca {
namespace {
constexpr double kEps = std::numeric_limits<double>::epsilon();
// Eigenvalues closer than this (relative to ||T|| = 1) share an eigenspace numerically: their
// inverse-iteration vectors are orthogonalised against each other (LAPACK dstein's ORTOL).
constexpr double kClusterTolerance = 1e-3;
constexpr int kInverseIterations = 4;
// Bisection stops at this interval width (||T|| = 1); each inverse iteration then shrinks the other
// eigenvectors' components by (width / gap), and the Rayleigh quotient gives the value to rounding.
constexpr double kBisectionWidth = 1e-11;
}  // namespace

void SymmetricTopEigensolver::compute(const Eigen::Ref<const Eigen::MatrixXd>& a, Eigen::Index count) {
  const Eigen::Index n = a.rows();
  count = std::clamp<Eigen::Index>(count, 0, n);
  size_ = n;
  values_.resize(count);
  vectors_.resize(n, count);
  scale_ = 0.0;
  if (n == 0) return;
  tridiagonal_.compute(a);
  const Eigen::VectorXd d = tridiagonal_.diagonal();
  const Eigen::VectorXd e = tridiagonal_.subDiagonal();

  // Work on T / ||T||_inf so that pivot guards and tolerances are scale free.
  double norm = 0.0;
  for (Eigen::Index i = 0; i < n; ++i)
    norm = std::max(norm, std::abs(d(i)) + (i > 0 ? std::abs(e(i - 1)) : 0.0) + (i + 1 < n ? std::abs(e(i)) : 0.0));
  scale_ = norm;
  tridiagonal_vectors_.setZero(n, count);
  if (!(norm > 0.0)) {  // the zero matrix: every vector is an eigenvector
    values_.setZero();
    for (Eigen::Index c = 0; c < count; ++c) tridiagonal_vectors_(c, c) = 1.0;
  } else {
    diag_.resize(n);
    offdiag_.assign(n, 0.0);
    offdiag_sq_.assign(n, 0.0);
    for (Eigen::Index i = 0; i < n; ++i) diag_[i] = d(i) / norm;
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
      offdiag_[i] = e(i) / norm;
      offdiag_sq_[i] = offdiag_[i] * offdiag_[i];
    }
    pivmin_ = std::numeric_limits<double>::min() * 4.0;
    bisect_largest_scaled(count);
    for (Eigen::Index c = 0; c < count; ++c) inverse_iteration(values_(c), c);
    sort_descending();
    values_ *= norm;
  }
  vectors_.noalias() = tridiagonal_.matrixQ() * tridiagonal_vectors_;
}

Eigen::Index SymmetricTopEigensolver::count_less_scaled(double x) const {
  Eigen::Index count = 0;
  count_less_scaled(&x, 1, &count);
  return count;
}

// Sturm counts (eigenvalues of T / scale below x[c]) for several shifts at once: the recurrences
// are independent, so their divisions overlap instead of waiting on each other.
void SymmetricTopEigensolver::count_less_scaled(const double* x, Eigen::Index shifts, Eigen::Index* counts) const {
  const Eigen::Index n = static_cast<Eigen::Index>(diag_.size());
  sturm_.resize(static_cast<std::size_t>(shifts));
  double* q = sturm_.data();
  for (Eigen::Index c = 0; c < shifts; ++c) {
    q[c] = diag_[0] - x[c];
    if (std::abs(q[c]) < pivmin_) q[c] = -pivmin_;
    counts[c] = q[c] < 0.0;
  }
  for (Eigen::Index i = 1; i < n; ++i) {
    for (Eigen::Index c = 0; c < shifts; ++c) {
      q[c] = diag_[i] - x[c] - offdiag_sq_[i - 1] / q[c];
      if (std::abs(q[c]) < pivmin_) q[c] = -pivmin_;
      counts[c] += q[c] < 0.0;
    }
  }
}

Eigen::Index SymmetricTopEigensolver::count_greater(double x) const {
  const Eigen::Index n = size_;
  if (n == 0) return 0;
  if (!(scale_ > 0.0)) return x < 0.0 ? n : 0;
  // count_less counts eigenvalues <= x as well when a pivot is exactly zero; that is the
  // boundary case and either answer is a valid rounding.
  return n - count_less_scaled(x / scale_);
}

// values_(c) = the c-th largest eigenvalue of T / scale to within kBisectionWidth; inverse iteration
// then refines it (Rayleigh quotient), so bisection need not run to full precision. Multisection:
// each round evaluates Sturm counts at 8 points per eigenvalue in one vector, shrinking every
// interval 9-fold (12 rounds instead of 38 bisections).
void SymmetricTopEigensolver::bisect_largest_scaled(Eigen::Index count) {
  const Eigen::Index n = static_cast<Eigen::Index>(diag_.size());
  const double margin = 4.0 * static_cast<double>(n) * kEps + 2.0 * pivmin_;  // Gershgorin: inside [-1, 1]
  lower_.assign(count, -1.0 - margin);
  upper_.assign(count, 1.0 + margin);
  points_.resize(count);
  point_counts_.resize(count);
  Vec8d fraction;
  for (int l = 0; l < 8; ++l) fraction[l] = (l + 1) / 9.0;
  for (int round = 0; round < 40; ++round) {
    bool converged = true;
    for (Eigen::Index c = 0; c < count; ++c) {
      points_[c] = lower_[c] + (upper_[c] - lower_[c]) * fraction;
      converged = converged && upper_[c] - lower_[c] <= kBisectionWidth;
    }
    if (converged) break;
    count_less_multi(count);
    for (Eigen::Index c = 0; c < count; ++c) {
      // Counts grow with the point; the target (ascending index n-1-c) lies above every point with
      // at most n-1-c eigenvalues below it.
      int below = 0;
      while (below < 8 && point_counts_[c][below] <= n - 1 - c) ++below;
      const double lower = below > 0 ? points_[c][below - 1] : lower_[c];
      const double upper = below < 8 ? points_[c][below] : upper_[c];
      lower_[c] = lower;
      upper_[c] = upper;
    }
  }
  for (Eigen::Index c = 0; c < count; ++c) values_(c) = 0.5 * (lower_[c] + upper_[c]);
}

// Sturm counts at the 8 points of every interval, the recurrences of all intervals interleaved.
void SymmetricTopEigensolver::count_less_multi(Eigen::Index count) {
  const Eigen::Index n = static_cast<Eigen::Index>(diag_.size());
  const Vec8d pivmin = Vec8d{} + pivmin_;
  sturm_multi_.resize(count);
  for (Eigen::Index c = 0; c < count; ++c) {
    Vec8d q = diag_[0] - points_[c];
    q = (q < pivmin && q > -pivmin) ? -pivmin : q;
    point_counts_[c] = -(q < 0.0);  // a true comparison is -1 in every bit
    sturm_multi_[c] = q;
  }
  for (Eigen::Index i = 1; i < n; ++i) {
    for (Eigen::Index c = 0; c < count; ++c) {
      Vec8d q = (diag_[i] - points_[c]) - offdiag_sq_[i - 1] / sturm_multi_[c];
      q = (q < pivmin && q > -pivmin) ? -pivmin : q;
      point_counts_[c] -= (q < 0.0);
      sturm_multi_[c] = q;
    }
  }
}

void SymmetricTopEigensolver::sort_descending() {
  for (Eigen::Index c = 1; c < values_.size(); ++c)
    for (Eigen::Index b = c; b > 0 && values_(b) > values_(b - 1); --b) {
      std::swap(values_(b), values_(b - 1));
      tridiagonal_vectors_.col(b).swap(tridiagonal_vectors_.col(b - 1));
    }
}

// Solves (T - lambda I) x = b a few times (tridiagonal LU with partial pivoting, tiny pivots
// replaced by eps), orthogonalising against earlier vectors of the same cluster (as dstein), and
// replaces values_(column) by the Rayleigh quotient of the result.
void SymmetricTopEigensolver::inverse_iteration(double lambda, Eigen::Index column) {
  const Eigen::Index n = static_cast<Eigen::Index>(diag_.size());
  lu_diag_.assign(n, 0.0);
  lu_super_.assign(n, 0.0);
  lu_super2_.assign(n, 0.0);
  lu_lower_.assign(n, 0.0);
  lu_swapped_.assign(n, 0);
  rhs_.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    lu_diag_[i] = diag_[i] - lambda;
    if (i + 1 < n) lu_super_[i] = offdiag_[i];
  }
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    const double below = offdiag_[i];
    if (std::abs(lu_diag_[i]) >= std::abs(below)) {
      if (std::abs(lu_diag_[i]) < kEps) lu_diag_[i] = std::copysign(kEps, lu_diag_[i]);
      const double l = below / lu_diag_[i];
      lu_lower_[i] = l;
      lu_diag_[i + 1] -= l * lu_super_[i];
    } else {  // swap rows i and i+1
      const double l = lu_diag_[i] / below;
      lu_swapped_[i] = 1;
      lu_lower_[i] = l;
      lu_diag_[i] = below;
      const double old_super = lu_super_[i];
      lu_super_[i] = lu_diag_[i + 1];
      lu_diag_[i + 1] = old_super - l * lu_diag_[i + 1];
      if (i + 2 < n) {
        lu_super2_[i] = lu_super_[i + 1];
        lu_super_[i + 1] = -l * lu_super_[i + 1];
      }
    }
  }
  if (std::abs(lu_diag_[n - 1]) < kEps) lu_diag_[n - 1] = std::copysign(kEps, lu_diag_[n - 1]);
  for (Eigen::Index i = 0; i < n; ++i) lu_diag_[i] = 1.0 / lu_diag_[i];  // back-substitution multiplies

  auto x = tridiagonal_vectors_.col(column);
  for (Eigen::Index i = 0; i < n; ++i)  // deterministic and unstructured: no eigenvector is orthogonal to it
    x(i) = 1.0 + static_cast<double>((i * 7919 + 3) % 17) / 17.0;
  Eigen::Index cluster_begin = column;
  while (cluster_begin > 0 && std::abs(values_(cluster_begin - 1) - lambda) < kClusterTolerance) --cluster_begin;

  for (int iteration = 0; iteration < kInverseIterations; ++iteration) {
    x /= x.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < n; ++i) rhs_[i] = x(i);
    for (Eigen::Index i = 0; i + 1 < n; ++i) {  // forward: L with the row swaps
      if (lu_swapped_[i]) std::swap(rhs_[i], rhs_[i + 1]);
      rhs_[i + 1] -= lu_lower_[i] * rhs_[i];
    }
    for (Eigen::Index i = n - 1; i >= 0; --i) {  // back: U has two superdiagonals
      double value = rhs_[i];
      if (i + 1 < n) value -= lu_super_[i] * rhs_[i + 1];
      if (i + 2 < n) value -= lu_super2_[i] * rhs_[i + 2];
      rhs_[i] = value * lu_diag_[i];
    }
    for (Eigen::Index i = 0; i < n; ++i) x(i) = rhs_[i];
    x /= x.norm();
    for (int round = 0; round < 2; ++round) {
      for (Eigen::Index other = cluster_begin; other < column; ++other) {
        const auto previous = tridiagonal_vectors_.col(other);
        x -= previous.dot(x) * previous;
      }
      x /= x.norm();
    }
  }
  double quotient = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) quotient += diag_[i] * x(i) * x(i);
  for (Eigen::Index i = 0; i + 1 < n; ++i) quotient += 2.0 * offdiag_[i] * x(i) * x(i + 1);
  values_(column) = quotient;
}

}  // namespace wam::pca
