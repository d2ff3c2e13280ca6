#include "wamsep/paired_contrast.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <span>
#include <stdexcept>
#include <functional>

#include "analysis/contrast_flip_tables.hpp"
#include "analysis/random_stream.hpp"

namespace wam::analysis {

const char* flip_scheme_name(FlipScheme scheme) {
  switch (scheme) {
    case FlipScheme::exact: return "exact";
    case FlipScheme::sequential: return "sequential";
    case FlipScheme::none: return "none";
  }
  return "?";
}

namespace {

// Sample standard deviation (n - 1) of a column; 0 for fewer than 2 values.
double column_sd(const Eigen::Ref<const Eigen::VectorXd>& values) {
  const auto n = values.size();
  if (n < 2) return 0.0;
  const double mean = values.mean();
  return std::sqrt((values.array() - mean).square().sum() / static_cast<double>(n - 1));
}

Eigen::MatrixXd rows_of(const std::vector<const float*>& rows, std::int64_t dim) {
  // Column by column: contiguous writes into the column-major matrix (row by row strides them by N).
  const auto n = static_cast<Eigen::Index>(rows.size());
  Eigen::MatrixXd out(n, dim);
  for (Eigen::Index j = 0; j < dim; ++j)
    for (Eigen::Index i = 0; i < n; ++i) out(i, j) = static_cast<double>(rows[static_cast<std::size_t>(i)][j]);
  return out;
}

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The same values row-major, each row one contiguous, vectorised float -> double conversion. The rows
// are held 8 doubles apart beyond `dim` (a block of a wider matrix): at D = 2048 a stride of 16 KiB
// would map the rows' elements to one cache set, which GEMM's packing and the column sums read
// together.
struct RowMajorRows {
  RowMatrixXd storage;
  Eigen::Block<const RowMatrixXd> rows;
  RowMajorRows(const std::vector<const float*>& source, std::int64_t dim)
      : storage(static_cast<Eigen::Index>(source.size()), dim + 8), rows(storage, 0, 0, storage.rows(), dim) {
    for (Eigen::Index i = 0; i < storage.rows(); ++i)
      storage.row(i).head(dim) = Eigen::Map<const Eigen::RowVectorXf>(source[static_cast<std::size_t>(i)], dim).cast<double>();
  }
  RowMajorRows(const RowMajorRows&) = delete;  // `rows` views `storage`
  RowMajorRows& operator=(const RowMajorRows&) = delete;
};

// G = D D' (lower triangle computed, then mirrored) and C = X- D'. Eigen's matrix products pack
// their operands, so a row-major D and X- give the same bits as column-major ones; below Eigen's
// GEMM threshold (depth + rows + cols < 20) the product is a coefficient-wise one whose sums run
// in a storage-dependent order, so tiny rows keep the column-major copies.
template <class Matrix>
void gram_and_clean(const Matrix& D, const Matrix& X, Eigen::MatrixXd& G, Eigen::MatrixXd& C) {
  G = Eigen::MatrixXd::Zero(D.rows(), D.rows());
  G.selfadjointView<Eigen::Lower>().rankUpdate(D);
  G = G.selfadjointView<Eigen::Lower>();
  C = X * D.transpose();
}

bool reaches(double flipped, double observed) {
  return flipped >= observed - kContrastTieTolerance * std::max(1.0, std::abs(observed));
}

// Sign vectors v = first .. first + count - 1 of the exact enumeration: s_k = -1 where bit k of v
// is set (k < free_signs <= 63), s_k = +1 for the others.
void exact_signs(std::uint64_t first, Eigen::Index count, SignWords& signs) {
  signs.per_flip = 1;
  signs.count = count;
  signs.words.resize(static_cast<std::size_t>(count));
  for (Eigen::Index b = 0; b < count; ++b) signs.words[static_cast<std::size_t>(b)] = first + static_cast<std::uint64_t>(b);
}

// ceil(n / 64) words per flip from RandomStream(seed, key, index), in order.
void random_signs(Eigen::Index n, Eigen::Index count, std::uint64_t seed, std::uint64_t key, std::uint64_t index, SignWords& signs) {
  RandomStream random(seed, key, index);
  signs.per_flip = (n + 63) / 64;
  signs.count = count;
  signs.words.resize(static_cast<std::size_t>(count * signs.per_flip));
  for (auto& word : signs.words) word = random.next();
}

// flip_test on sign words: evaluate(signs, values) fills values (K x signs.count).
template <class Evaluate>
FlipTest flip_test_words(Eigen::Index n, bool even, const std::vector<double>& observed, Evaluate&& evaluate, std::uint64_t seed,
                         std::uint64_t key, std::uint64_t stream_base, int max_flips, const std::vector<double>& bounds,
                         std::span<const int> chunks = kFlipChunks) {
  if (max_flips < 1) throw std::invalid_argument(fmt::format("flip_test: max_flips {} < 1", max_flips));
  const std::size_t K = observed.size();
  std::vector<std::int64_t> reached(K, 0), stopped_at(K, 0);  // stopped_at 0: not stopped
  auto count = [&](const Eigen::MatrixXd& values, std::int64_t first_flip, bool sequential) {
    for (Eigen::Index b = 0; b < values.cols(); ++b)
      for (std::size_t i = 0; i < K; ++i) {
        if (stopped_at[i] != 0 || !reaches(values(static_cast<Eigen::Index>(i), b), observed[i])) continue;
        if (++reached[i] == kStopExceedances && sequential) stopped_at[i] = first_flip + b + 1;
      }
  };
  FlipTest test;
  test.p.assign(K, 1.0);
  SignWords signs;
  Eigen::MatrixXd values;
  const Eigen::Index free_signs = even ? n - 1 : n;
  if (free_signs <= kExactFlipPairs - 1) {
    test.scheme = FlipScheme::exact;
    const std::int64_t total = std::int64_t{1} << free_signs;
    for (std::int64_t first = 0; first < total; first += kFlipBatch) {
      exact_signs(static_cast<std::uint64_t>(first), static_cast<Eigen::Index>(std::min<std::int64_t>(kFlipBatch, total - first)), signs);
      evaluate(signs, values);
      count(values, first, false);
      test.evaluated += signs.count;
    }
    test.flips = total;
    for (std::size_t i = 0; i < K; ++i) test.p[i] = static_cast<double>(reached[i]) / static_cast<double>(total);
    return test;
  }
  test.scheme = FlipScheme::sequential;
  std::int64_t drawn = 0;
  auto all_stopped = [&] { return std::all_of(stopped_at.begin(), stopped_at.end(), [](std::int64_t v) { return v != 0; }); };
  for (std::uint64_t batch = 0; drawn < max_flips && !all_stopped(); ++batch) {
    const auto count_here = static_cast<Eigen::Index>(std::min<std::int64_t>(kFlipBatch, max_flips - drawn));
    random_signs(n, count_here, seed, key, stream_base + batch, signs);
    // The batch's flips in order, chunk by chunk, until every statistic has stopped: the flips a
    // whole batch would evaluate beyond that point change no count.
    Eigen::Index done = 0;
    for (std::size_t c = 0; done < count_here && !all_stopped(); ++c) {
      const Eigen::Index size =
          std::min<Eigen::Index>(c < chunks.size() ? chunks[c] : kFlipBatch, count_here - done);
      evaluate(signs.span(done, size), values);
      count(values, drawn + done, true);
      done += size;
      test.evaluated += size;
    }
    drawn += count_here;
  }
  for (std::size_t i = 0; i < K; ++i) {
    test.p[i] = stopped_at[i] ? static_cast<double>(kStopExceedances) / static_cast<double>(stopped_at[i])
                              : static_cast<double>(reached[i] + 1) / static_cast<double>(max_flips + 1);
    // With an analytic bound: Bonferroni over the two valid p-values.
    if (i < bounds.size() && bounds[i] < 1) test.p[i] = std::min(1.0, 2.0 * std::min(test.p[i], bounds[i]));
    test.flips = std::max(test.flips, stopped_at[i] ? stopped_at[i] : std::int64_t{max_flips});
  }
  return test;
}

}  // namespace

double consistency_bound(std::int64_t n, double consistency) {
  const double ratio = std::sqrt(static_cast<double>(n) * consistency);  // |sum_k d_k| / sqrt(sum_k |d_k|^2)
  return ratio > 1 ? std::exp(-0.5 * (ratio - 1) * (ratio - 1)) : 1.0;
}

FlipTest flip_test(Eigen::Index n, bool even, const std::vector<double>& observed,
                   const std::function<Eigen::MatrixXd(const Eigen::MatrixXd&)>& evaluate, std::uint64_t seed, std::uint64_t key,
                   std::uint64_t stream_base, int max_flips, const std::vector<double>& bounds, bool chunked) {
  return flip_test_words(
      n, even, observed, [&](const SignSpan& signs, Eigen::MatrixXd& values) { values = evaluate(sign_matrix(signs, n)); }, seed, key,
      stream_base, max_flips, bounds, chunked ? std::span<const int>(kFlipChunks) : std::span<const int>());
}

std::vector<ContrastStatistics> flipped_statistics(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C,
                                                   const std::vector<int>& clean_pair, const Eigen::MatrixXd& S) {
  const Eigen::Index P = G.rows(), B = S.cols();
  const double trace = G.trace();
  const Eigen::MatrixXd GS = G * S;
  const Eigen::VectorXd q = (S.array() * GS.array()).colwise().sum().transpose();
  const Eigen::Index F = std::min<Eigen::Index>(kContrastFolds, P);
  const double zero_norm = 8.0 * static_cast<double>(P) * std::numeric_limits<double>::epsilon() * trace;
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(P, B);
  if (P >= 2)
    for (Eigen::Index f = 0; f < F; ++f) {
      std::vector<Eigen::Index> in;
      for (Eigen::Index k = f; k < P; k += F) in.push_back(k);
      const auto n = static_cast<Eigen::Index>(in.size());
      Eigen::MatrixXd Gff(n, n), Sf(n, B), GSf(n, B);
      for (Eigen::Index i = 0; i < n; ++i) {
        Sf.row(i) = S.row(in[static_cast<std::size_t>(i)]);
        GSf.row(i) = GS.row(in[static_cast<std::size_t>(i)]);
        for (Eigen::Index j = 0; j < n; ++j) Gff(i, j) = G(in[static_cast<std::size_t>(i)], in[static_cast<std::size_t>(j)]);
      }
      const Eigen::MatrixXd A = Gff * Sf;  // the fold's own part of G s
      const Eigen::MatrixXd out = GSf - A;  // (G s_{-f})_k for k in the fold
      // |sum_{j not in f} s_j d_j|^2 = s'Gs - 2 s_f'(Gs)_f + s_f' G_ff s_f
      const Eigen::RowVectorXd norm2 = q.transpose() - 2.0 * (Sf.array() * GSf.array()).colwise().sum().matrix() +
                                       (Sf.array() * A.array()).colwise().sum().matrix();
      for (Eigen::Index b = 0; b < B; ++b) {
        if (!(norm2[b] > zero_norm)) continue;
        const double inv = 1.0 / std::sqrt(norm2[b]);
        for (Eigen::Index i = 0; i < n; ++i) Z(in[static_cast<std::size_t>(i)], b) = Sf(i, b) * out(i, b) * inv;
      }
    }
  // Clean sample i of pair k is x-_k + (1 - s_k) / 2 d_k under the flip s; its projection on
  // sum_j s_j d_j gains (1 - s_k) / 2 (G s)_k.
  Eigen::MatrixXd CS = C * S;
  for (std::size_t i = 0; i < clean_pair.size(); ++i) {
    const int k = clean_pair[i];
    if (k < 0) continue;
    const auto row = static_cast<Eigen::Index>(i);
    CS.row(row).array() += 0.5 * (1.0 - S.row(k).array()) * GS.row(k).array();
  }
  std::vector<ContrastStatistics> stats(static_cast<std::size_t>(B));
  for (Eigen::Index b = 0; b < B; ++b) {
    auto& s = stats[static_cast<std::size_t>(b)];
    s.consistency = trace > 0 ? q[b] / (static_cast<double>(P) * trace) : 0.0;
    if (P >= 2) s.effect_size = capped_ratio(Z.col(b).mean(), column_sd(Z.col(b)));
    s.shift_to_spread = capped_ratio(q[b] / static_cast<double>(P), column_sd(CS.col(b)));
  }
  return stats;
}

PairedContrast paired_contrast(const std::vector<const float*>& contrasts, const std::vector<const float*>& clean,
                               const std::vector<int>& given_pairs, std::int64_t dim, std::uint64_t seed, std::uint64_t key,
                               int max_flips) {
  if (max_flips < 1) throw std::invalid_argument(fmt::format("paired_contrast: max_flips {} < 1", max_flips));
  const std::vector<int> clean_pair = given_pairs.empty() ? std::vector<int>(clean.size(), -1) : given_pairs;
  if (clean_pair.size() != clean.size())
    throw std::invalid_argument(fmt::format("paired_contrast: {} clean pairs for {} clean samples", clean_pair.size(), clean.size()));
  PairedContrast result;
  const auto P = static_cast<Eigen::Index>(contrasts.size());
  if (P == 0) {
    result.mean = Eigen::VectorXf::Zero(dim);
    result.note = "no pairs: every statistic is 0 and every p-value 1";
    return result;
  }
  Eigen::MatrixXd G, C;
  if (dim + P + static_cast<Eigen::Index>(clean.size()) < 20) {
    const Eigen::MatrixXd D = rows_of(contrasts, dim);
    result.mean = D.colwise().mean().transpose().cast<float>();
    gram_and_clean(D, rows_of(clean, dim), G, C);
  } else {
    const RowMajorRows D(contrasts, dim);
    // m, in float: its double sums run row by row, in another order than the column-major ones, so
    // they may differ by rounding (where the sums are inexact) and the float m by an ulp at worst;
    // on every row compared (synthetic float32 / float16-valued rows, N = 2-1000) no float differed.
    Eigen::RowVectorXd sum = D.rows.row(0);
    for (Eigen::Index k = 1; k < P; ++k) sum += D.rows.row(k);
    result.mean = (sum / static_cast<double>(P)).transpose().cast<float>();
    gram_and_clean(D.rows, RowMajorRows(clean, dim).rows, G, C);
  }
  const ContrastStatistics observed = flipped_statistics(G, C, clean_pair, Eigen::MatrixXd::Ones(P, 1)).front();
  result.observed = observed;
  const double q = Eigen::VectorXd::Ones(P).dot(G * Eigen::VectorXd::Ones(P));
  result.mean_norm = std::sqrt(std::max(q, 0.0)) / static_cast<double>(P);
  if (P < 2) {
    result.note = "fewer than 2 pairs: effect_size 0 and every p-value 1 (no null to compare with)";
    result.observed.effect_size = 0;
    return result;
  }
  if (!(G.trace() > 0)) {
    result.note = "zero contrast (every d_k = 0): every statistic is 0 and every p-value 1";
    return result;
  }
  const std::vector<double> observed_values{observed.consistency, observed.effect_size, observed.shift_to_spread};
  const std::vector<double> bounds{consistency_bound(P, observed.consistency)};
  FlipTest test;
  if (P <= ContrastFlipTables::kMaxPairs) {
    ContrastFlipTables tables(G, C, clean_pair);
    test = flip_test_words(
        P, true, observed_values, [&](const SignSpan& signs, Eigen::MatrixXd& values) { tables.evaluate(signs, values); }, seed, key,
        kContrastStreamBase, max_flips, bounds);
  } else {
    ContrastFlipProducts products(G, C, clean_pair);
    test = flip_test_words(
        P, true, observed_values, [&](const SignSpan& signs, Eigen::MatrixXd& values) { products.evaluate(signs, values); }, seed,
        key, kContrastStreamBase, max_flips, bounds, kProductFlipChunks);
  }
  result.scheme = test.scheme;
  result.flips = test.flips;
  result.p_consistency = test.p[0];
  result.p_effect_size = test.p[1];
  result.p_shift_to_spread = test.p[2];
  return result;
}

}  // namespace wam::analysis

namespace wam::analysis {

ContrastTransfer contrast_transfer(const std::vector<const float*>& source, const std::vector<const float*>& target,
                                   std::int64_t dim, std::uint64_t seed, std::uint64_t key, std::uint64_t stream_base, int max_flips) {
  ContrastTransfer out;
  if (source.empty() || target.empty()) {
    out.note = "a task without pairs: cosine 0, residuals 1, p-value 1";
    return out;
  }
  const Eigen::MatrixXd A = rows_of(source, dim), B = rows_of(target, dim);
  const Eigen::VectorXd ma = A.colwise().mean().transpose(), mb = B.colwise().mean().transpose();
  const double na = ma.norm(), nb = mb.norm();
  if (!(na > 0) || !(nb > 0)) {
    out.note = "a zero mean contrast: cosine 0, residuals 1, p-value 1";
    out.norm_ratio = na > 0 ? 0.0 : 0.0;
    return out;
  }
  out.cosine = ma.dot(mb) / (na * nb);
  out.norm_ratio = nb / na;
  out.gamma = ma.dot(mb) / (na * na);
  out.residual = (mb - out.gamma * ma).norm() / nb;
  out.residual_unit = (mb - ma).norm() / nb;
  const auto P = B.rows();
  if (P < 2) {
    out.note = "fewer than 2 target pairs: p-value 1 (no null to compare with)";
    return out;
  }
  const Eigen::VectorXd u = B * ma / na;  // d_bk . m_a / |m_a|
  // The statistic of the test: the target's contrasts along m_a, sum_k s_k u_k (a cosine would not
  // do: a consistent target's flipped mean keeps |cos| near 1 whatever the signs). Hoeffding's bound
  // exp(-(sum u)^2 / (2 sum u^2)) on its tail joins the sequential p-value (Bonferroni).
  const LinearFlipTable along(u);
  const double observed = u.sum(), energy = u.squaredNorm();
  const double bound = observed > 0 && energy > 0 ? std::exp(-observed * observed / (2 * energy)) : 1.0;
  const FlipTest test = flip_test_words(
      P, false, {observed}, [&](const SignSpan& signs, Eigen::MatrixXd& values) { along.evaluate(signs, values); }, seed, key,
      stream_base, max_flips, {bound});
  out.p_cosine = test.p[0];
  out.scheme = test.scheme;
  out.flips = test.flips;
  return out;
}

}  // namespace wam::analysis
