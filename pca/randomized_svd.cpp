// Streaming randomized SVD by randomized block Krylov iteration on the Gram operator A'A
// (Halko, Martinsson & Tropp 2011, Sec. 4.4-4.5; Musco & Musco 2015), one pass per block:
//   Q_0 = orth(Omega), Omega D x l Gaussian (wam::NormalSampler, column-major order), l = k + p;
//   pass j: W_j = A'A Q_j (GramOperatorPass: float32 GEMMs per row block, double accumulation);
//           Q_{j+1} = orth(W_j minus its projection on K = [Q_0 .. Q_j]) (Householder QR, double);
//   Rayleigh-Ritz on the whole Krylov basis K: H = K'A'AK = K'[W_0 .. W_q] (no further pass),
//   H = U diag(lambda) U', singular values sqrt(lambda), V = K U, top k.
// Keeping every block (not only the last, as plain subspace iteration does) costs (q+1) D l
// doubles of state and nothing in passes, and converges far faster on slowly decaying spectra:
// on 5000 x 512 with sigma_i = 1/(1+i), k = 64, p = 10, subspace iteration needs 8 passes for a
// top-64 relative error of 1e-3, block Krylov 3 passes for 6e-3 and 4 passes for 2e-5.
//
// Default power_iterations q = 3, i.e. 4 passes: on 5000 x 512, sigma_i ~ 1/(1+i), k = 64 (the
// numpy case of tests/test_randomized_svd) the top-64 singular values are within 4e-5 (relative) and
// the mean squared cosine of the principal angles is 0.999995; q = 2 gives 9e-3, too far from the
// 1e-3 target. Each pass costs 4 m D l flops (two GEMMs): 100 000 x 2048 at l = 74 is 6e10 flops
// per pass, so the passes' time is that count over the machine's GEMM rate (measured:
// bench/basis_bench.py, docs/benchmarks.md).
//
// Deterministic: bitwise identical for any thread count (see GramOperatorPass); the block size of
// the source changes only float32 rounding inside the per-block GEMMs (~1e-7 relative).
// V's columns follow the sign convention "largest-magnitude component positive".
#include "wamsep/randomized_svd.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pca/gram_operator_pass.hpp"
#include "pca/normal_sampler.hpp"
#include "pca/orthonormal_basis.hpp"

namespace wam::pca {
namespace {

constexpr int kDefaultPowerIterations = 3;

void project_out(const Eigen::Ref<const Eigen::MatrixXd>& K, Eigen::Ref<Eigen::MatrixXd> Z) {
  if (K.cols() == 0) return;
  for (int round = 0; round < 2; ++round) Z.noalias() -= K * (K.transpose() * Z);
}

// The next Krylov block: an orthonormal basis of Z's part orthogonal to K (K orthonormal), by
// Householder QR. Where that part is numerically rank deficient (an invariant subspace was found,
// or rank(A) is small) QR's filler columns need not be orthogonal to K; those are replaced by the
// unit vectors least covered by K and the block so far, orthogonalised (deterministic).
Eigen::MatrixXd next_krylov_block(const Eigen::Ref<const Eigen::MatrixXd>& K, Eigen::MatrixXd Z) {
  project_out(K, Z);
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(Z);
  Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(Z.rows(), Z.cols());
  project_out(K, Q);
  for (Eigen::Index c = 0; c < Q.cols(); ++c) {
    project_out(Q.leftCols(c), Q.col(c));
    double norm = Q.col(c).norm();
    if (norm < 0.5) {
      Eigen::VectorXd covered = Eigen::VectorXd::Zero(Q.rows());
      if (K.cols() > 0) covered += K.rowwise().squaredNorm();
      if (c > 0) covered += Q.leftCols(c).rowwise().squaredNorm();
      Eigen::Index least = 0;
      covered.minCoeff(&least);
      Q.col(c) = Eigen::VectorXd::Unit(Q.rows(), least);
      project_out(K, Q.col(c));
      project_out(Q.leftCols(c), Q.col(c));
      norm = Q.col(c).norm();  // >= 1 - (columns so far) / dim > 0: the basis never exceeds dim
    }
    Q.col(c) /= norm;
  }
  return Q;
}

void validate(Eigen::Index cols, const RandomizedSvdOptions& options) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("randomized_svd: " + what); };
  if (options.k < 1 || options.k > cols)
    fail("need 1 <= k <= columns (k = " + std::to_string(options.k) + ", columns = " + std::to_string(cols) + ")");
  if (options.oversampling < 0) fail("oversampling must be >= 0");
  if (options.power_iterations < -1) fail("power_iterations must be >= 0, or -1 for the default");
  if (options.threads < 1) fail("threads must be >= 1");
}

}  // namespace

RandomizedSvdResult randomized_svd(const RowBlockSource& source, const RandomizedSvdOptions& options) {
  validate(source.cols(), options);
  GramOperatorPass gram(source.cols(), std::min<Eigen::Index>(options.k + options.oversampling, source.cols()), options.threads);
  return randomized_svd(source.cols(), source.rows(), [&](const Eigen::Ref<const Eigen::MatrixXd>& Q, Eigen::Ref<Eigen::MatrixXd> W,
                                                          double* squared_norm) { return gram.apply(source, Q, W, squared_norm); },
                        options);
}

RandomizedSvdResult randomized_svd(Eigen::Index cols, Eigen::Index source_rows, const GramPass& apply,
                                   const RandomizedSvdOptions& options) {
  validate(cols, options);
  const Eigen::Index dim = cols, k = options.k;
  const Eigen::Index block = std::min<Eigen::Index>(k + options.oversampling, dim);
  const int power_iterations = options.power_iterations < 0 ? kDefaultPowerIterations : options.power_iterations;
  const Eigen::Index max_basis = std::min<Eigen::Index>(dim, block * (power_iterations + 1));

  Eigen::MatrixXd omega(dim, block);
  NormalSampler sampler(options.seed);
  for (Eigen::Index c = 0; c < block; ++c)
    for (Eigen::Index r = 0; r < dim; ++r) omega(r, c) = sampler.normal();

  Eigen::MatrixXd K(dim, max_basis), W(dim, max_basis);  // Krylov basis and A'A K
  K.leftCols(block) = next_krylov_block(K.leftCols(0), std::move(omega));
  RandomizedSvdResult result;
  Eigen::Index used = 0, width = block;
  for (int pass = 0; pass <= power_iterations && width > 0; ++pass) {
    const Eigen::Index rows = apply(K.middleCols(used, width), W.middleCols(used, width),
                                    pass == 0 ? &result.total_squared_norm : nullptr);
    if (rows != source_rows)
      throw std::runtime_error("randomized_svd: the source yielded " + std::to_string(rows) + " rows, expected " +
                               std::to_string(source_rows));
    result.rows = rows;
    result.passes = pass + 1;
    const Eigen::Index next = std::min(block, max_basis - used - width);
    if (pass < power_iterations && next > 0)
      K.middleCols(used + width, next) =
          next_krylov_block(K.leftCols(used + width), W.middleCols(used, width).leftCols(next));
    used += width;
    width = next;
  }

  // Rayleigh-Ritz: eigenpairs of H = K'A'AK, largest first.
  Eigen::MatrixXd H = K.leftCols(used).transpose() * W.leftCols(used);
  H = 0.5 * (H + H.transpose()).eval();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(H);
  const Eigen::MatrixXd top = eigen.eigenvectors().rightCols(k).rowwise().reverse();
  result.V.noalias() = K.leftCols(used) * top;
  result.singular_values = eigen.eigenvalues().tail(k).reverse().cwiseMax(0.0).cwiseSqrt();
  for (Eigen::Index c = 0; c < k; ++c) make_largest_component_positive(result.V.col(c));
  return result;
}

}  // namespace wam::pca
