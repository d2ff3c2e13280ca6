// Block Krylov with Rayleigh-Ritz and thick restarts (the block form of Krylov-Schur):
//   Q = orthonormal basis, grown a block at a time by the images A S of the last block S
//   (orthogonalised twice against Q, classical Gram-Schmidt, deflating columns that vanish);
//   T = Q' A Q grown by the new block's rows and columns only; after each block the Ritz pairs of
//   T; stop once the top k have residuals ||A y - theta y|| <= kKrylovResidual * theta (A Q is
//   kept, so residuals cost no product).
//   When Q is full, restart from the top Ritz vectors (their images are A Q times the Ritz
//   coefficients, again no product) and continue from their residuals.
// Why a block: a product with A reads all P x D floats once whatever the block's width, and up
// to a few columns the arithmetic hides under that read; a block also finds clustered top
// eigenvalues (noise-dominated spectra) that a single vector converges to slowly.
// Why twelve blocks between restarts: a restart discards the Krylov space's polynomial, and on
// clustered spectra every restart costs products (measured on bench/scaling.py's dumps at P = 1000:
// 316 products with 6 blocks, 200 with 12, 188 with 24); past 12 the Rayleigh-Ritz step, cubic in
// the basis, costs more than the products it saves. That a step's other work stays small is why a
// basis this large pays: Ritz vectors are formed for the top k only (all kept ones at a restart).
#include "pca/block_krylov.hpp"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "pca/normal_sampler.hpp"

namespace wam::pca {
namespace {

constexpr std::uint64_t kStartSeed = 0x5eed'b10c'c0de'0001ULL;
constexpr Eigen::Index kBlocksPerRestart = 12;

// Orthogonalises the columns of s against q.leftCols(used) (two rounds of block classical
// Gram-Schmidt, h: scratch of capacity x s.cols()) and then each other (two rounds per column);
// returns how many independent columns it kept, moved to the front of s.
Eigen::Index orthogonalise_block(const Eigen::MatrixXd& q, Eigen::Index used, Eigen::MatrixXd& s, Eigen::MatrixXd& h) {
  const Eigen::Index width = s.cols();
  Eigen::VectorXd before(width);
  for (Eigen::Index c = 0; c < width; ++c) before(c) = s.col(c).norm();
  if (used > 0)
    for (int round = 0; round < 2; ++round) {
      h.topRows(used).noalias() = q.leftCols(used).transpose() * s;
      s.noalias() -= q.leftCols(used) * h.topRows(used);
    }
  Eigen::Index kept = 0;
  for (Eigen::Index c = 0; c < width; ++c) {
    if (!(before(c) > 0.0) || !std::isfinite(before(c))) continue;
    auto v = s.col(c);
    for (int round = 0; round < 2 && kept > 0; ++round) v -= s.leftCols(kept) * (s.leftCols(kept).transpose() * v);
    const double after = v.norm();
    if (!(after > 1e-10 * before(c))) continue;  // (numerically) inside the span already
    s.col(kept++) = v / after;
  }
  return kept;
}

// Columns from.. of s: standard normal entries.
void fill_normal(NormalSampler& sampler, Eigen::MatrixXd& s, Eigen::Index from) {
  for (Eigen::Index c = from; c < s.cols(); ++c)
    for (Eigen::Index i = 0; i < s.rows(); ++i) s(i, c) = sampler.normal();
}

}  // namespace

KrylovEigenpairs top_covariance_eigenpairs(const kernels::FloatRows& x, const double* mean, Eigen::Index k,
                                           const double* hint, double floor, int max_products,
                                           const KrylovCertificate* certify) {
  const Eigen::Index n = x.cols;
  const Eigen::Index block = std::min<Eigen::Index>(n, std::max<Eigen::Index>(k + 1, 4));
  const Eigen::Index capacity =
      std::min<Eigen::Index>(n, std::max<Eigen::Index>(kBlocksPerRestart * block, 2 * k + 2 * block));
  // Ritz pairs a restart keeps: half the basis, at least k and a block.
  const Eigen::Index keep_at_restart = std::min(capacity, std::max(k + block, capacity / 2));
  const Eigen::Index most_ritz = std::max(k, keep_at_restart);
  // Every D-sized buffer is allocated here, once, not per step (fresh pages cost more than a step).
  Eigen::MatrixXd q(n, capacity), aq(n, capacity), t(capacity, capacity), s(n, block), as(n, block),
      h(capacity, block), coefficients(capacity, most_ritz), y(n, most_ritz), ay(n, most_ritz), residual(n, k);
  Eigen::VectorXd theta(most_ritz);
  Eigen::Index used = 0;
  KrylovEigenpairs result;

  NormalSampler sampler(kStartSeed);
  fill_normal(sampler, s, 0);
  if (hint) s.col(0) = Eigen::Map<const Eigen::VectorXd>(hint, n);

  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> rayleigh_ritz(capacity);
  // The top `count` Ritz pairs of T: theta, y = Q c, ay = A Q c (leading columns).
  const auto ritz_pairs = [&](Eigen::Index count) {
    for (Eigen::Index i = 0; i < count; ++i) {  // descending
      theta(i) = rayleigh_ritz.eigenvalues()(used - 1 - i);
      coefficients.col(i).head(used) = rayleigh_ritz.eigenvectors().col(used - 1 - i);
    }
    const auto c = coefficients.topLeftCorner(used, count);
    y.leftCols(count).noalias() = q.leftCols(used) * c;
    ay.leftCols(count).noalias() = aq.leftCols(used) * c;
  };
  Eigen::VectorXd next_y(n), next_ay(n);
  const auto finish = [&](Eigen::Index count, bool converged) {
    result.converged = converged;
    result.values = theta.head(count);
    result.vectors = y.leftCols(count);
    result.residual_norm = residual.leftCols(count).norm();
    result.next_value = 0.0, result.next_residual = 0.0;
    if (used > count) {  // the next Ritz pair, apart from the returned ones (their bytes stay as they are)
      result.next_value = rayleigh_ritz.eigenvalues()(used - 1 - count);
      const auto c = rayleigh_ritz.eigenvectors().col(used - 1 - count);
      next_y.noalias() = q.leftCols(used) * c;
      next_ay.noalias() = aq.leftCols(used) * c;
      result.next_residual = (next_ay - result.next_value * next_y).norm();
    }
    return result;
  };
  double target = kKrylovResidual;  // the residual certificate, relative; certify may tighten it
  std::vector<std::pair<int, double>> progress;  // (products, worst residual / its tolerance) per block
  for (;;) {
    const Eigen::Index fresh = orthogonalise_block(q, used, s, h);
    const bool invariant = fresh == 0;  // Q spans an invariant subspace: its Ritz pairs are exact
    if (!invariant) {
      kernels::covariance_product(x, mean, s.data(), n, fresh, as.data(), n);
      result.products += static_cast<int>(fresh);
      q.middleCols(used, fresh) = s.leftCols(fresh);
      aq.middleCols(used, fresh) = as.leftCols(fresh);
      // T's new columns Q' A S and, by symmetry, its new rows.
      const Eigen::Index grown = used + fresh;
      t.block(0, used, grown, fresh).noalias() = q.leftCols(grown).transpose() * as.leftCols(fresh);
      auto corner = t.block(used, used, fresh, fresh);
      corner = 0.5 * (corner + corner.transpose()).eval();
      t.block(used, 0, fresh, used) = t.block(0, used, used, fresh).transpose();
      used = grown;
    }
    rayleigh_ritz.compute(t.topLeftCorner(used, used));  // ascending
    const Eigen::Index count = std::min(k, used);
    ritz_pairs(count);
    residual.leftCols(count).noalias() = ay.leftCols(count) - y.leftCols(count) * theta.head(count).asDiagonal();
    double worst = 0.0;  // the largest residual in units of its tolerance
    for (Eigen::Index i = 0; i < count; ++i)
      worst = std::max(worst, residual.col(i).norm() / (target * std::max({theta(i), floor, 1e-300})));
    if (invariant || used == n) return finish(count, true);
    if (worst <= 1.0) {
      if (!certify || !*certify) return finish(count, true);
      const double excess = (*certify)(finish(count, true));
      if (!(excess > 1.0)) return result;
      if (!std::isfinite(excess) || target < 1e-13) return finish(count, false);  // beyond double: the explicit route
      target /= 2.0 * excess;
      worst *= 2.0 * excess;  // in units of the new target
      progress.clear();  // the rate of decrease starts again at the new target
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
    if (give_up) return finish(count, false);
    if (used + block <= capacity) {
      s.leftCols(fresh) = as.leftCols(fresh);
      fill_normal(sampler, s, fresh);  // refill deflated columns with fresh directions
      continue;
    }
    // Thick restart: keep the top Ritz vectors (orthonormal, with their images; T = diag theta up to
    // rounding, recomputed), continue from the residuals of the leading block of them.
    const Eigen::Index keep = std::min(used, keep_at_restart);
    ritz_pairs(keep);
    q.leftCols(keep) = y.leftCols(keep);
    aq.leftCols(keep) = ay.leftCols(keep);
    auto kept = t.topLeftCorner(keep, keep);
    kept.noalias() = y.leftCols(keep).transpose() * ay.leftCols(keep);
    kept = 0.5 * (kept + kept.transpose()).eval();
    used = keep;
    const Eigen::Index from = std::min(block, keep);
    s.leftCols(from) = ay.leftCols(from) - y.leftCols(from) * theta.head(from).asDiagonal();
    fill_normal(sampler, s, from);
  }
}

}  // namespace wam::pca
