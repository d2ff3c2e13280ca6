#pragma once
// Paired-contrast statistics of one row (docs/method.md, "Paired-contrast statistics"): what an
// open-loop shift (ActAdd) needs, measured on the row's pairs d_k = x+_k - x-_k, k = 1..N, in the
// full D dimensions (float32 in, double math):
//  - mean_norm        |m|, m = mean_k d_k (the ActAdd vector at gamma = 1);
//  - consistency      c = |m|^2 / mean_k |d_k|^2 in [0, 1]: 1 when every pair moved by the same
//                     vector, about 1/N when the signs are random;
//  - effect_size      the cross-fitted paired effect size along m: pairs are dealt to F = min(5, N)
//                     folds (pair k in fold k mod F, no randomness); fold f's pairs are projected on
//                     the mean of the other folds' pairs, z_k = d_k . m_{-f} / |m_{-f}|, and
//                     effect_size = mean(z) / s.d.(z) over all N held-out projections;
//  - shift_to_spread  |m| / s.d. of the clean samples (every x-) along m / |m|.
// Each with a p-value from the sign-flip null (flipping d_k's sign = swapping pair k's labels, so
// that pair k's clean sample becomes x+_k; clean samples in no pair, and every clean sample of a row
// whose samples serve in several pairs, stay clean), all three on the same flips:
//  - exact:      N <= kExactFlipPairs: every sign vector with s_N = +1 (2^(N-1) of them, the
//                statistics are even in s), p = #{T(s) >= T(1)} / 2^(N-1);
//  - sequential: Besag & Clifford (1991): flips drawn until kStopExceedances of them reach the
//                observed value (p = h / l at the l-th flip) or max_flips are drawn (p = (g + 1) /
//                (max_flips + 1), g of them reached it).
// Every statistic of a flip batch is computed from the Gram matrix G = D D' (N x N) and C = X- D'
// (clean x N): O(N^2 + N n-) per flip. Flip j of batch b (kFlipBatch flips each) is drawn from
// RandomStream(seed, key, kContrastStreamBase + b): ceil(N / 64) words per flip, in order; pair k is
// flipped when bit k % 64 of the flip's word k / 64 is set.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace wam::analysis {

inline constexpr int kContrastFolds = 5;
inline constexpr int kExactFlipPairs = 13;         // 4096 sign vectors
// The sequential scheme's default maximum: p >= 1 / 2049 = 4.9e-4 from the flips alone (the cost of a
// strong row is ~2 N^2 multiply-adds per flip); the consistency's bound goes below it.
inline constexpr int kDefaultContrastFlips = 1 << 11;
inline constexpr int kStopExceedances = 10;
inline constexpr int kFlipBatch = 256;
// A sequential batch's flips are evaluated in these chunks, in order (the rest of the batch after
// the last), and the batch ends at the first chunk after which every statistic has stopped: the
// counts, p-values and flips are those of whole batches, the flips past the stopping point unpaid.
inline constexpr std::array<int, 4> kFlipChunks{16, 32, 64, 144};
// Above 64 pairs each chunk is a matrix product whose packing of [G; C] costs about as much as 10
// flips (at N = 1000), so the chunks are fewer and larger there.
inline constexpr std::array<int, 2> kProductFlipChunks{64, 192};
inline constexpr std::uint64_t kContrastStreamBase = std::uint64_t{1} << 63;
// A flipped statistic counts as reaching the observed one within this relative tolerance (the
// identity flip reproduces it exactly; others equal to it up to rounding are ties).
inline constexpr double kContrastTieTolerance = 1e-9;

enum class FlipScheme { exact, sequential, none };
const char* flip_scheme_name(FlipScheme scheme);

struct ContrastStatistics {
  double consistency = 0, effect_size = 0, shift_to_spread = 0;
};

struct PairedContrast {
  double mean_norm = 0;
  ContrastStatistics observed;
  double p_consistency = 1, p_effect_size = 1, p_shift_to_spread = 1;
  FlipScheme scheme = FlipScheme::none;
  std::int64_t flips = 0;  // sign vectors evaluated (the most any of the three needed)
  Eigen::VectorXf mean;    // m, D values
  std::string note;        // "" or why a value is a stated one (fewer than 2 pairs, zero contrast)
};

// `contrasts`: the row's N d_k, `clean`: its clean samples, each `dim` floats; clean_pair[i]: the
// pair whose x- clean sample i is (-1: none, or a sample held fixed under the flips); empty: all -1.
// max_flips >= 1.
PairedContrast paired_contrast(const std::vector<const float*>& contrasts, const std::vector<const float*>& clean,
                               const std::vector<int>& clean_pair, std::int64_t dim, std::uint64_t seed, std::uint64_t key,
                               int max_flips = kDefaultContrastFlips);

// How task a's mean contrast m_a serves task b at the same (layer, timestep) (docs/method.md,
// "Transfer between tasks"), from the d_k of both; p_cosine from flips of b's d_k (exact or
// sequential as above, not even: 2^N_b sign vectors when N_b <= kExactFlipPairs - 1): the chance
// that b's contrasts, with random signs, point along m_a as much as they do.
struct ContrastTransfer {
  double cosine = 0;         // cos(m_a, m_b)
  double norm_ratio = 0;     // |m_b| / |m_a|
  double gamma = 0;          // the best scale of a's vector for b: m_a . m_b / |m_a|^2
  double residual = 1;       // |m_b - gamma m_a| / |m_b| = sqrt(1 - cos^2)
  double residual_unit = 1;  // |m_b - m_a| / |m_b|: a's vector applied as it is (gamma = 1)
  double p_cosine = 1;
  FlipScheme scheme = FlipScheme::none;
  std::int64_t flips = 0;
  std::string note;  // "" or why the values are stated ones (a zero mean contrast, fewer than 2 pairs)
};
inline constexpr std::uint64_t kTransferStreamBase = kContrastStreamBase + (std::uint64_t{1} << 40);
ContrastTransfer contrast_transfer(const std::vector<const float*>& source, const std::vector<const float*>& target,
                                   std::int64_t dim, std::uint64_t seed, std::uint64_t key, std::uint64_t stream_base,
                                   int max_flips = kDefaultContrastFlips);

// A sign-flip test of K statistics of n signed items on the same flips (the scheme above):
// evaluate(S) gives the K x B statistics of the sign vectors in S's columns (n x B); `even`: the
// statistics are even in s, so the exact scheme fixes s_n = +1. Exact when the free signs number
// at most kExactFlipPairs - 1; sequential flips from RandomStream(seed, key, stream_base + batch).
struct FlipTest {
  FlipScheme scheme = FlipScheme::none;
  std::int64_t flips = 0;      // as PairedContrast::flips
  std::int64_t evaluated = 0;  // sign vectors evaluate() was given (>= flips; the batch's rest is skipped)
  std::vector<double> p;
};
// bounds[i] < 1: an analytic bound on statistic i's sign-flip p-value, combined with the sequential
// one as p = min(1, 2 min(p_sequential, bound)) (Bonferroni: valid, and below the flips' floor).
// chunked = false evaluates every sequential batch whole (the former schedule: the same FlipTest but
// for `evaluated`).
FlipTest flip_test(Eigen::Index n, bool even, const std::vector<double>& observed,
                   const std::function<Eigen::MatrixXd(const Eigen::MatrixXd&)>& evaluate, std::uint64_t seed, std::uint64_t key,
                   std::uint64_t stream_base, int max_flips, const std::vector<double>& bounds = {}, bool chunked = true);
// McDiarmid's bound on P(|sum_k s_k d_k| >= observed) under random signs s, from N and the observed
// consistency c: exp(-(sqrt(N c) - 1)^2 / 2) where N c > 1, else 1 (|sum s_k d_k| changes by at most
// 2 |d_k| with s_k, and its mean is at most sqrt(sum |d_k|^2)).
double consistency_bound(std::int64_t n, double consistency);

// The statistics of the sign vectors in the columns of S (N x B, entries +-1) from G = D D',
// C = X- D' and clean_pair (exposed for the tests' differential check).
std::vector<ContrastStatistics> flipped_statistics(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C,
                                                   const std::vector<int>& clean_pair, const Eigen::MatrixXd& S);

}  // namespace wam::analysis
