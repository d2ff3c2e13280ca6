// The paired-contrast statistics (wamsep/paired_contrast.hpp): each statistic against a direct
// computation from the d_k, the exact and sequential sign-flip p-values, the stated values of
// degenerate rows, calibration on null rows, and the steering cases of issue 29 (a consistent
// offset hidden in a large spread; a per-pair random-sign shift; added noise).
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "analysis/random_stream.hpp"
#include "paired_contrast_rows.hpp"
#include "wamsep/paired_contrast.hpp"

using namespace wam;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;
using testing::make_row;
using testing::Row;

namespace {

// The statistics computed directly from the d_k (no Gram matrix), for the sign vector s.
analysis::ContrastStatistics direct(const Row& row, const Eigen::VectorXd& s) {
  const Eigen::Index P = row.d.rows();
  Eigen::MatrixXd d = row.d.cast<double>();
  for (Eigen::Index k = 0; k < P; ++k) d.row(k) *= s[k];
  const Eigen::RowVectorXd m = d.colwise().mean();
  analysis::ContrastStatistics out;
  out.consistency = m.squaredNorm() / (d.rowwise().squaredNorm().mean());
  const Eigen::Index F = std::min<Eigen::Index>(analysis::kContrastFolds, P);
  Eigen::VectorXd z(P);
  for (Eigen::Index f = 0; f < F; ++f) {
    Eigen::RowVectorXd rest = Eigen::RowVectorXd::Zero(d.cols());
    for (Eigen::Index k = 0; k < P; ++k)
      if (k % F != f) rest += d.row(k);
    for (Eigen::Index k = f; k < P; k += F) z[k] = d.row(k).dot(rest) / rest.norm();
  }
  const double sd = std::sqrt((z.array() - z.mean()).square().sum() / static_cast<double>(P - 1));
  out.effect_size = z.mean() / sd;
  Eigen::MatrixXd clean = row.neg.cast<double>();  // pair k's clean sample is pos_k where s_k = -1
  for (Eigen::Index k = 0; k < P; ++k)
    if (s[k] < 0) clean.row(k) = row.pos.row(k).cast<double>();
  const Eigen::VectorXd y = clean * (m.transpose() / m.norm());
  const double sd_clean = std::sqrt((y.array() - y.mean()).square().sum() / static_cast<double>(y.size() - 1));
  out.shift_to_spread = m.norm() / sd_clean;
  return out;
}

}  // namespace

TEST_CASE("paired_contrast: each statistic equals its direct computation, for any sign vector") {
  const Row row = make_row(17, 6, 2.0, 1.0, 0.7, false, 3);
  const Eigen::MatrixXd D = row.d.cast<double>();
  const Eigen::MatrixXd G = D * D.transpose(), C = row.neg.cast<double>() * D.transpose();
  std::mt19937 rng(5);
  std::bernoulli_distribution coin;
  Eigen::MatrixXd S(17, 4);
  for (Eigen::Index b = 0; b < S.cols(); ++b)
    for (Eigen::Index k = 0; k < 17; ++k) S(k, b) = b == 0 || coin(rng) ? 1.0 : -1.0;
  const auto flipped = analysis::flipped_statistics(G, C, row.clean_pair(), S);
  for (Eigen::Index b = 0; b < S.cols(); ++b) {
    const auto want = direct(row, S.col(b));
    CHECK_THAT(flipped[b].consistency, WithinRel(want.consistency, 1e-9));
    CHECK_THAT(flipped[b].effect_size, WithinRel(want.effect_size, 1e-8));
    CHECK_THAT(flipped[b].shift_to_spread, WithinRel(want.shift_to_spread, 1e-8));
  }
  const auto result = row.contrast(1, 2);
  const auto want = direct(row, Eigen::VectorXd::Ones(17));
  CHECK_THAT(result.observed.consistency, WithinRel(want.consistency, 1e-9));
  CHECK_THAT(result.observed.effect_size, WithinRel(want.effect_size, 1e-8));
  CHECK_THAT(result.observed.shift_to_spread, WithinRel(want.shift_to_spread, 1e-8));
  CHECK_THAT(result.mean_norm, WithinRel(D.colwise().mean().norm(), 1e-9));
  CHECK_THAT(static_cast<double>(result.mean[0]), WithinRel(D.col(0).mean(), 1e-6));
  CHECK(result.note.empty());
}

TEST_CASE("paired_contrast: exact p-values enumerate every sign vector at N <= 13") {
  const Row row = make_row(9, 4, 1.0, 0.6, 1.0, false, 11);
  const auto result = row.contrast(1, 2);
  REQUIRE(result.scheme == analysis::FlipScheme::exact);
  CHECK(result.flips == 256);
  const auto observed = direct(row, Eigen::VectorXd::Ones(9));
  int at_least[3] = {0, 0, 0};
  for (int v = 0; v < 256; ++v) {
    Eigen::VectorXd s = Eigen::VectorXd::Ones(9);
    for (int k = 0; k < 8; ++k)
      if ((v >> k) & 1) s[k] = -1;
    const auto t = direct(row, s);
    at_least[0] += t.consistency >= observed.consistency * (1 - 1e-9);
    at_least[1] += t.effect_size >= observed.effect_size - 1e-9 * std::max(1.0, std::abs(observed.effect_size));
    at_least[2] += t.shift_to_spread >= observed.shift_to_spread * (1 - 1e-9);
  }
  CHECK(result.p_consistency == at_least[0] / 256.0);
  CHECK(result.p_effect_size == at_least[1] / 256.0);
  CHECK(result.p_shift_to_spread == at_least[2] / 256.0);
}

TEST_CASE("paired_contrast: sequential p-values stop at the 10th exceedance or at the maximum") {
  // A strong offset: no flip reaches it, p = 1 / (max + 1) after max flips.
  const Row strong = make_row(24, 5, 1.0, 3.0, 0.3, false, 7);
  const auto s = strong.contrast(1, 2, 1000);
  REQUIRE(s.scheme == analysis::FlipScheme::sequential);
  CHECK(s.flips == 1000);
  // consistency: Bonferroni with McDiarmid's bound, 2 min(1 / 1001, bound)
  CHECK(s.p_consistency == std::min(1.0, 2 * std::min(1.0 / 1001.0, analysis::consistency_bound(24, s.observed.consistency))));
  CHECK(analysis::consistency_bound(24, s.observed.consistency) == std::exp(-0.5 * std::pow(std::sqrt(24 * s.observed.consistency) - 1, 2)));
  CHECK(analysis::consistency_bound(24, 1.0 / 24) == 1.0);
  CHECK(s.p_effect_size == 1.0 / 1001.0);
  // Random signs: p = 10 / l, l the flip of the 10th exceedance, well before the maximum.
  const Row random = make_row(24, 5, 1.0, 3.0, 0.3, true, 8);
  const auto r = random.contrast(1, 2, 100000);
  CHECK(r.flips < 100000);
  CHECK(r.p_consistency > 0.01);
  // Deterministic: the same seed and key give the same flips; another key other flips.
  const auto again = random.contrast(1, 2, 100000);
  CHECK(again.p_consistency == r.p_consistency);
  CHECK(again.p_effect_size == r.p_effect_size);
  // Flip j of batch 0 flips pair k where bit k of the j-th word of RandomStream(seed, key, 2^63) is set:
  // reproduce the first flip's statistics directly.
  analysis::RandomStream stream(1, 2, analysis::kContrastStreamBase);
  const std::uint64_t word = stream.next();
  Eigen::VectorXd signs(24);
  for (int k = 0; k < 24; ++k) signs[k] = ((word >> k) & 1u) ? -1.0 : 1.0;
  const Eigen::MatrixXd D = random.d.cast<double>();
  const auto first = analysis::flipped_statistics(D * D.transpose(), random.neg.cast<double>() * D.transpose(), random.clean_pair(), signs);
  CHECK_THAT(first.front().consistency, WithinRel(direct(random, signs).consistency, 1e-9));
}

TEST_CASE("paired_contrast: a consistent offset hidden in a large spread is consistent and significant; random signs and noise are not") {
  // Offset 1 against a state spread of 10 (shift_to_spread ~ 0.1: the hinge loss of such a row is high).
  const Row hidden = make_row(30, 16, 10.0, 1.0, 0.05, false, 21);
  const auto h = hidden.contrast(1, 2);
  CHECK(h.observed.consistency > 0.9);
  CHECK(h.observed.shift_to_spread < 0.3);
  CHECK(h.observed.effect_size > 5);
  CHECK(h.p_consistency < 1e-3);
  CHECK(h.p_effect_size < 1e-3);
  const Row signs = make_row(30, 16, 10.0, 1.0, 0.05, true, 22);
  const auto s = signs.contrast(1, 2);
  CHECK(s.observed.consistency < 0.3);
  CHECK(s.p_effect_size > 0.01);
  const Row noise = make_row(30, 16, 1.0, 0.0, 3.0, false, 23);
  const auto n = noise.contrast(1, 2);
  CHECK(n.observed.consistency < 0.2);
}

TEST_CASE("paired_contrast: fewer than 2 pairs and zero contrast hold stated values, never NaN") {
  const Row one = make_row(1, 3, 1.0, 1.0, 0.1, false, 1);
  const auto a = one.contrast(1, 2);
  CHECK(a.observed.effect_size == 0);
  CHECK(a.p_consistency == 1);
  CHECK(a.scheme == analysis::FlipScheme::none);
  CHECK(!a.note.empty());
  CHECK(std::isfinite(a.observed.shift_to_spread));
  Row zero = make_row(6, 3, 1.0, 0.0, 0.0, false, 2);
  zero.d.setZero();
  const auto z = zero.contrast(1, 2);
  CHECK(z.observed.consistency == 0);
  CHECK(z.observed.effect_size == 0);
  CHECK(z.observed.shift_to_spread == 0);
  CHECK(z.p_effect_size == 1);
  CHECK(!z.note.empty());
}

TEST_CASE("paired_contrast: on null rows each p-value is at most 0.05 in a binomial share of them") {
  // 200 rows whose pos and neg samples are independent draws of one distribution (exchangeable in
  // each pair), N = 20 (sequential): under the null each p-value
  // is super-uniform; Binomial(200, 0.05) exceeds 21 with probability < 1e-3.
  int small[3] = {0, 0, 0};
  for (unsigned r = 0; r < 200; ++r) {
    const Row row = make_row(20, 8, 1.0, 0.0, 0.0, false, 1000 + r, true);  // pos, neg independent states
    const auto c = row.contrast(7, r);
    small[0] += c.p_consistency <= 0.05;
    small[1] += c.p_effect_size <= 0.05;
    small[2] += c.p_shift_to_spread <= 0.05;
  }
  for (int i = 0; i < 3; ++i) {
    INFO("statistic " << i << ": " << small[i] << " of 200 rows at p <= 0.05");
    CHECK(small[i] <= 21);
    CHECK(small[i] >= 1);  // and not degenerate (Binomial(200, 0.05) = 0 with probability 3.5e-5)
  }
}

TEST_CASE("contrast_transfer: a shared offset direction transfers with residual near 0, an orthogonal one does not") {
  const Row a = make_row(20, 8, 10.0, 1.0, 0.05, false, 31);
  Row b = make_row(20, 8, 10.0, 1.0, 0.05, false, 32);
  b.d *= 1.5f;  // the same direction, 1.5 x the norm
  const auto shared = analysis::contrast_transfer(a.contrasts(), b.contrasts(), 8, 1, 2, analysis::kTransferStreamBase, 2000);
  CHECK(shared.cosine > 0.99);
  CHECK(shared.residual < 0.1);
  CHECK_THAT(shared.norm_ratio, WithinRel(b.d.cast<double>().colwise().mean().norm() / a.d.cast<double>().colwise().mean().norm(), 1e-9));
  CHECK_THAT(shared.gamma, WithinRel(shared.cosine * shared.norm_ratio, 1e-9));
  CHECK_THAT(shared.residual, WithinAbs(std::sqrt(std::max(0.0, 1 - shared.cosine * shared.cosine)), 1e-6));
  // No flip reaches the observed sum along m_a; Hoeffding's bound is below the flips' floor.
  double sum = 0, energy = 0;
  const Eigen::VectorXd ma = a.d.cast<double>().colwise().mean().transpose();
  for (Eigen::Index k = 0; k < b.d.rows(); ++k) {
    const double u = b.d.row(k).cast<double>().dot(ma) / ma.norm();
    sum += u, energy += u * u;
  }
  CHECK_THAT(shared.p_cosine, WithinRel(2 * std::min(1.0 / 2001.0, std::exp(-sum * sum / (2 * energy))), 1e-9));
  CHECK(shared.p_cosine < 1e-3);
  Row c = make_row(20, 8, 10.0, 0.0, 0.05, false, 33);
  for (Eigen::Index k = 0; k < c.d.rows(); ++k) c.d(k, 1) += 1.0f;  // offset along another axis
  const auto orthogonal = analysis::contrast_transfer(a.contrasts(), c.contrasts(), 8, 1, 2, analysis::kTransferStreamBase);
  CHECK(std::abs(orthogonal.cosine) < 0.2);
  CHECK(orthogonal.residual > 0.95);
  CHECK(orthogonal.p_cosine > 0.01);
}

TEST_CASE("contrast_transfer: on null targets p_cosine is at most 0.05 in a binomial share of them") {
  const Row source = make_row(20, 8, 1.0, 1.0, 0.1, false, 40);
  int small = 0;
  for (unsigned r = 0; r < 200; ++r) {
    const Row target = make_row(20, 8, 1.0, 0.0, 0.0, false, 2000 + r, true);
    small += analysis::contrast_transfer(source.contrasts(), target.contrasts(), 8, 7, r, analysis::kTransferStreamBase).p_cosine <= 0.05;
  }
  INFO(small << " of 200 null targets at p <= 0.05");
  CHECK(small <= 21);  // Binomial(200, 0.05) exceeds 21 with probability < 1e-3
}

namespace {

// The FlipTest of a row's three statistics with flipped_statistics as the evaluation (the reference
// route), on the flips paired_contrast draws; chunked or with every batch whole.
analysis::FlipTest reference_flip_test(const Row& row, std::uint64_t seed, std::uint64_t key, int max_flips, bool chunked) {
  const Eigen::MatrixXd D = row.d.cast<double>();
  const Eigen::MatrixXd G = D * D.transpose(), C = row.neg.cast<double>() * D.transpose();
  const auto clean_pair = row.clean_pair();
  const auto observed = analysis::flipped_statistics(G, C, clean_pair, Eigen::MatrixXd::Ones(D.rows(), 1)).front();
  const auto evaluate = [&](const Eigen::MatrixXd& S) {
    const auto stats = analysis::flipped_statistics(G, C, clean_pair, S);
    Eigen::MatrixXd values(3, S.cols());
    for (Eigen::Index b = 0; b < S.cols(); ++b) values.col(b) << stats[b].consistency, stats[b].effect_size, stats[b].shift_to_spread;
    return values;
  };
  return analysis::flip_test(D.rows(), true, {observed.consistency, observed.effect_size, observed.shift_to_spread}, evaluate, seed, key,
                             analysis::kContrastStreamBase, max_flips, {analysis::consistency_bound(D.rows(), observed.consistency)},
                             chunked);
}

}  // namespace

TEST_CASE("paired_contrast: batches evaluated in chunks give the FlipTest of whole batches and stop inside a batch") {
  struct Case {
    const char* name;
    Row row;
    int max_flips;
  };
  const std::vector<Case> cases{
      {"null, N = 24 (stops at flip 22, in the first batch)", make_row(24, 6, 1.0, 0.0, 1.0, false, 8), 2048},
      {"weak offset, N = 24 (stops at flip 548, in the third batch)", make_row(24, 6, 1.0, 0.45, 1.0, false, 12), 2048},
      {"strong offset, N = 24 (draws all 1000)", make_row(24, 6, 1.0, 1.0, 1.0, false, 12), 1000},
      {"weak offset, N = 70 (the products route, stops at flip 101)", make_row(70, 6, 1.0, 0.3, 1.0, false, 8), 2048},
      {"random signs, N = 70 (the products route, stops at flip 797)", make_row(70, 6, 1.0, 2.0, 1.0, true, 12), 2048},
      {"strong offset, N = 70 (the products route, draws all 600)", make_row(70, 6, 1.0, 2.0, 1.0, false, 8), 600},
  };
  int stopped_inside = 0, drew_all = 0, later_batch = 0;
  for (const auto& c : cases) {
    INFO(c.name);
    const auto whole = reference_flip_test(c.row, 1, 2, c.max_flips, false);
    const auto chunked = reference_flip_test(c.row, 1, 2, c.max_flips, true);
    REQUIRE(whole.scheme == analysis::FlipScheme::sequential);
    CHECK(chunked.scheme == whole.scheme);
    CHECK(chunked.flips == whole.flips);
    CHECK(chunked.p == whole.p);
    // Whole batches evaluate up to the batch's end; chunks up to the first chunk end at or past the stop.
    const std::int64_t batch_end = std::min<std::int64_t>((whole.flips + analysis::kFlipBatch - 1) / analysis::kFlipBatch * analysis::kFlipBatch, c.max_flips);
    CHECK(whole.evaluated == batch_end);
    CHECK(chunked.evaluated >= chunked.flips);
    CHECK(chunked.evaluated <= whole.evaluated);
    if (whole.flips < c.max_flips) {
      CHECK(chunked.evaluated < whole.evaluated);
      ++stopped_inside;
      later_batch += whole.flips > analysis::kFlipBatch;
    } else {
      CHECK(chunked.evaluated == c.max_flips);
      ++drew_all;
    }
    // paired_contrast (the tables at N <= 64, the fold-ordered products above) gives the same p-values.
    const auto result = c.row.contrast(1, 2, c.max_flips);
    CHECK(result.flips == whole.flips);
    CHECK(result.p_consistency == whole.p[0]);
    CHECK(result.p_effect_size == whole.p[1]);
    CHECK(result.p_shift_to_spread == whole.p[2]);
  }
  CHECK(stopped_inside == 4);
  CHECK(later_batch == 2);
  CHECK(drew_all == 2);
}

TEST_CASE("contrast_transfer: chunked batches give the p-value of whole batches") {
  const Row source = make_row(20, 8, 1.0, 1.0, 0.1, false, 40);
  for (const unsigned seed : {2000u, 2001u, 2002u}) {
    const Row target = make_row(20, 8, 1.0, 0.3, 1.0, false, seed);
    const auto transfer = analysis::contrast_transfer(source.contrasts(), target.contrasts(), 8, 7, seed, analysis::kTransferStreamBase);
    const Eigen::VectorXd ma = source.d.cast<double>().colwise().mean().transpose();
    const Eigen::VectorXd u = target.d.cast<double>() * ma / ma.norm();
    const double observed = u.sum(), energy = u.squaredNorm();
    const double bound = observed > 0 ? std::exp(-observed * observed / (2 * energy)) : 1.0;
    const auto evaluate = [&](const Eigen::MatrixXd& S) { return Eigen::MatrixXd(u.transpose() * S); };
    const auto whole = analysis::flip_test(20, false, {observed}, evaluate, 7, seed, analysis::kTransferStreamBase,
                                           analysis::kDefaultContrastFlips, {bound}, false);
    const auto chunked = analysis::flip_test(20, false, {observed}, evaluate, 7, seed, analysis::kTransferStreamBase,
                                             analysis::kDefaultContrastFlips, {bound}, true);
    INFO("target seed " << seed << ": " << whole.flips << " flips");
    CHECK(chunked.p == whole.p);
    CHECK(chunked.flips == whole.flips);
    CHECK(transfer.flips == whole.flips);
    CHECK_THAT(transfer.p_cosine, WithinRel(whole.p[0], 1e-12));
  }
}
