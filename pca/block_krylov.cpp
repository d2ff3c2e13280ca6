// Block Krylov with Rayleigh-Ritz and thick restarts (the block form of Krylov-Schur):
//   Q = orthonormal basis, grown a block at a time by the images A S of the last block S
//   (orthogonalised twice against Q, classical Gram-Schmidt, deflating columns that vanish);
//   after each block the Ritz pairs of Q' A Q; stop once the top k have residuals
//   ||A y - theta y|| <= kKrylovResidual * theta_1 (A Q is kept, so residuals cost no product).
//   When Q is full, restart from the top Ritz vectors (their images are A Q times the Ritz
//   coefficients, again no product) and continue from their residuals.
// Why a block: a product with A reads all P x D floats once whatever the block's width, and up
// to a few columns the arithmetic hides under that read; a block also finds clustered top
// eigenvalues (noise-dominated spectra) that a single vector converges to slowly.
#include "pca/block_krylov.hpp"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "pca/normal_sampler.hpp"

namespace wam::pca {
namespace {

constexpr std::uint64_t kStartSeed = 0x5eed'b10c'c0de'0001ULL;

// Orthogonalises the columns of s against q.leftCols(used) and each other (two rounds each);
// returns how many independent columns it kept, moved to the front of s.
Eigen::Index orthogonalise_block(const Eigen::MatrixXd& q, Eigen::Index used, Eigen::MatrixXd& s) {
  Eigen::Index kept = 0;
  for (Eigen::Index c = 0; c < s.cols(); ++c) {
    Eigen::VectorXd v = s.col(c);
    const double before = v.norm();
    if (!(before > 0.0) || !std::isfinite(before)) continue;
    for (int round = 0; round < 2; ++round) {
      if (used > 0) v -= q.leftCols(used) * (q.leftCols(used).transpose() * v);
      if (kept > 0) v -= s.leftCols(kept) * (s.leftCols(kept).transpose() * v);
    }
    const double after = v.norm();
    if (!(after > 1e-10 * before)) continue;  // (numerically) inside the span already
    s.col(kept++) = v / after;
  }
  return kept;
}

}  // namespace

KrylovEigenpairs top_covariance_eigenpairs(const kernels::FloatRows& x, const double* mean, Eigen::Index k,
                                           const double* hint, double floor, int max_products) {
  const Eigen::Index n = x.cols;
  const Eigen::Index block = std::min<Eigen::Index>(n, std::max<Eigen::Index>(k + 1, 4));
  const Eigen::Index capacity = std::min<Eigen::Index>(n, std::max<Eigen::Index>(6 * block, 2 * k + 2 * block));
  Eigen::MatrixXd q(n, capacity), aq(n, capacity), s(n, block), as(n, block);
  Eigen::Index used = 0;
  KrylovEigenpairs result;

  NormalSampler sampler(kStartSeed);
  for (Eigen::Index c = 0; c < block; ++c)
    for (Eigen::Index i = 0; i < n; ++i) s(i, c) = sampler.normal();
  if (hint) s.col(0) = Eigen::Map<const Eigen::VectorXd>(hint, n);

  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> rayleigh_ritz;
  Eigen::VectorXd theta;
  Eigen::MatrixXd y, ay;
  std::vector<std::pair<int, double>> progress;  // (products, worst residual / its tolerance) per block
  for (;;) {
    const Eigen::Index fresh = orthogonalise_block(q, used, s);
    const bool invariant = fresh == 0;  // Q spans an invariant subspace: its Ritz pairs are exact
    if (!invariant) {
      kernels::covariance_product(x, mean, s.data(), n, fresh, as.data(), n);
      result.products += static_cast<int>(fresh);
      q.middleCols(used, fresh) = s.leftCols(fresh);
      aq.middleCols(used, fresh) = as.leftCols(fresh);
      used += fresh;
    }
    Eigen::MatrixXd t = q.leftCols(used).transpose() * aq.leftCols(used);
    t = 0.5 * (t + t.transpose()).eval();
    rayleigh_ritz.compute(t);  // ascending
    const Eigen::Index count = std::min(k, used);
    // Ritz pairs, descending: as many as a restart keeps (half the basis, at least k + a block).
    const Eigen::Index keep = std::min(used, std::max(k + block, capacity / 2));
    const Eigen::Index ritz = std::max(count, keep);
    Eigen::MatrixXd coefficients(used, ritz);
    theta.resize(ritz);
    for (Eigen::Index i = 0; i < ritz; ++i) {
      theta(i) = rayleigh_ritz.eigenvalues()(used - 1 - i);
      coefficients.col(i) = rayleigh_ritz.eigenvectors().col(used - 1 - i);
    }
    y.noalias() = q.leftCols(used) * coefficients;
    ay.noalias() = aq.leftCols(used) * coefficients;
    const Eigen::MatrixXd residual = ay.leftCols(count) - y.leftCols(count) * theta.head(count).asDiagonal();
    double worst = 0.0;  // the largest residual in units of its tolerance
    for (Eigen::Index i = 0; i < count; ++i)
      worst = std::max(worst, residual.col(i).norm() / (kKrylovResidual * std::max({theta(i), floor, 1e-300})));
    const bool converged = worst <= 1.0;
    if (converged || invariant || used == n) {
      result.converged = true;
      result.values = theta.head(count);
      result.vectors = y.leftCols(count);
      return result;
    }
    // Give up where the products would exceed the budget: now, or, past a third of it, at the rate
    // of decrease of the residuals over the last six blocks (restarts make it uneven).
    progress.emplace_back(result.products, worst);
    bool give_up = result.products + block > max_products;
    if (progress.size() >= 7 && 3 * result.products >= max_products && !give_up) {
      const auto& [then_products, then_worst] = progress[progress.size() - 7];
      const double rate = std::log(then_worst / worst) / (result.products - then_products);  // per product
      give_up = !(rate > 0.0) || result.products + std::log(worst) / rate > max_products;
    }
    if (give_up) {
      result.values = theta.head(count);
      result.vectors = y.leftCols(count);
      return result;  // not converged
    }
    if (used + block <= capacity) {
      s = as.leftCols(fresh);
      if (fresh < block) s.conservativeResize(n, fresh);
      s.conservativeResize(n, block);
      for (Eigen::Index c = fresh; c < block; ++c)  // refill deflated columns with fresh directions
        for (Eigen::Index i = 0; i < n; ++i) s(i, c) = sampler.normal();
      continue;
    }
    // Thick restart: keep the top Ritz vectors (orthonormal, with their images), continue from
    // the residuals of the leading block of them.
    q.leftCols(keep) = y.leftCols(keep);
    aq.leftCols(keep) = ay.leftCols(keep);
    used = keep;
    const Eigen::Index from = std::min(block, keep);
    s.leftCols(from) = ay.leftCols(from) - y.leftCols(from) * theta.head(from).asDiagonal();
    for (Eigen::Index c = from; c < block; ++c)
      for (Eigen::Index i = 0; i < n; ++i) s(i, c) = sampler.normal();
  }
}

}  // namespace wam::pca
