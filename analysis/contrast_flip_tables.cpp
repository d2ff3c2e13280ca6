#include "analysis/contrast_flip_tables.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "wamsep/paired_contrast.hpp"

namespace wam::analysis {

namespace {

constexpr double kRatioCap = 0x1p23;

using Values = Eigen::Map<Eigen::ArrayXd>;
using ConstValues = Eigen::Map<const Eigen::ArrayXd>;

// Sample standard deviation (n - 1) of n values about their mean; 0 for fewer than 2.
template <class Values>
double sample_sd(const Values& values, double mean) {
  const Eigen::Index n = values.size();
  return n < 2 ? 0.0 : std::sqrt((values - mean).square().sum() / static_cast<double>(n - 1));
}

// +1.0 or -1.0 (bit set), without a branch (the bits are random: a branch mispredicts half the time).
double sign_of_bit(std::uint64_t bit) { return std::bit_cast<double>(std::uint64_t{0x3FF0000000000000} | (bit << 63)); }

bool flipped(const std::uint64_t* words, Eigen::Index k) { return ((words[k / 64] >> (k % 64)) & 1u) != 0; }

// Pairs fold by fold (fold f = pairs f, f + F, ...): order[i] is the pair at position i, begin[f]
// fold f's first position (begin[F] = N); returns each pair's position.
std::vector<Eigen::Index> fold_order(Eigen::Index pairs, Eigen::Index folds, std::vector<Eigen::Index>& order,
                                     std::vector<Eigen::Index>& begin) {
  std::vector<Eigen::Index> position(static_cast<std::size_t>(pairs));
  for (Eigen::Index f = 0; f < folds; ++f) {
    begin.push_back(static_cast<Eigen::Index>(order.size()));
    for (Eigen::Index k = f; k < pairs; k += folds) {
      position[static_cast<std::size_t>(k)] = static_cast<Eigen::Index>(order.size());
      order.push_back(k);
    }
  }
  begin.push_back(pairs);
  return position;
}

}  // namespace

double capped_ratio(double numerator, double sd) {
  if (numerator == 0.0) return 0.0;
  return numerator / std::max(sd, std::abs(numerator) / kRatioCap);
}

SubsetSumTable::SubsetSumTable(const Eigen::MatrixXd& columns)
    : rows_(columns.rows()), chunks_((columns.cols() + 3) / 4) {
  const Eigen::Index n = columns.cols();
  if (n % 4 != 0) last_mask_ = (std::uint64_t{1} << (n % 4)) - 1;
  table_.assign(static_cast<std::size_t>(chunks_ * 16 * rows_), 0.0);
  for (Eigen::Index c = 0; c < chunks_; ++c)
    for (Eigen::Index pattern = 0; pattern < 16; ++pattern) {
      double* out = table_.data() + (c * 16 + pattern) * rows_;
      for (Eigen::Index t = 0; t < 4 && 4 * c + t < n; ++t) {
        const double sign = ((pattern >> t) & 1) ? -1.0 : 1.0;
        for (Eigen::Index i = 0; i < rows_; ++i) out[i] += sign * columns(i, 4 * c + t);
      }
    }
}

void SubsetSumTable::multiply(const std::uint64_t* words, double* out) const {
  auto row = [&](Eigen::Index c) {
    std::uint64_t pattern = (words[c / 16] >> (4 * (c % 16))) & 15u;
    if (c == chunks_ - 1) pattern &= last_mask_;
    return ConstValues(table_.data() + (c * 16 + static_cast<Eigen::Index>(pattern)) * rows_, rows_);
  };
  Values sum(out, rows_);
  if (chunks_ == 0) {
    sum.setZero();
    return;
  }
  sum = row(0);
  Eigen::Index c = 1;
  for (; c + 2 <= chunks_; c += 2) sum += row(c) + row(c + 1);
  if (c < chunks_) sum += row(c);
}

ContrastFlipTables::ContrastFlipTables(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C, const std::vector<int>& clean_pair)
    : pairs_(G.rows()), folds_(std::min<Eigen::Index>(kContrastFolds, G.rows())), trace_(G.trace()) {
  zero_norm_ = 8.0 * static_cast<double>(pairs_) * std::numeric_limits<double>::epsilon() * trace_;
  const std::vector<Eigen::Index> position = fold_order(pairs_, folds_, order_, fold_begin_);
  // Rows [0, N): G by position; [N, 2N): G without each fold's own block; [2N, 2N + clean): C.
  clean_rows_ = C.rows();
  Eigen::MatrixXd stacked(2 * pairs_ + clean_rows_, pairs_);
  for (Eigen::Index i = 0; i < pairs_; ++i) {
    const Eigen::Index k = order_[static_cast<std::size_t>(i)];
    stacked.row(i) = G.row(k);
    for (Eigen::Index j = 0; j < pairs_; ++j) stacked(pairs_ + i, j) = j % folds_ == k % folds_ ? 0.0 : G(k, j);
  }
  stacked.bottomRows(clean_rows_) = C;
  sums_ = SubsetSumTable(stacked);
  for (std::size_t i = 0; i < clean_pair.size(); ++i)
    if (clean_pair[i] >= 0)
      links_.push_back({static_cast<Eigen::Index>(i), clean_pair[i], position[static_cast<std::size_t>(clean_pair[i])]});
  stride_ = (stacked.rows() + 3) / 4 * 4;
  all_.assign(static_cast<std::size_t>(kLanes * stride_), 0.0);
  lanes_.resize(static_cast<std::size_t>(stride_));
  sign_.resize(static_cast<std::size_t>(pairs_));
  gs_.resize(static_cast<std::size_t>(pairs_));
  z_.resize(static_cast<std::size_t>(pairs_));
  cs_.resize(static_cast<std::size_t>(clean_rows_));
}

namespace {

// Lane l of pattern p: bit l of p (0 or 1), and the sign it gives (+1 or -1).
template <bool sign>
std::array<ContrastFlipTables::Lanes, 16> lanes_of_patterns() {
  std::array<ContrastFlipTables::Lanes, 16> out;
  for (std::size_t p = 0; p < 16; ++p)
    for (Eigen::Index l = 0; l < ContrastFlipTables::kLanes; ++l) {
      const double bit = static_cast<double>((p >> l) & 1u);
      out[p][l] = sign ? 1.0 - 2.0 * bit : bit;
    }
  return out;
}
alignas(32) const std::array<ContrastFlipTables::Lanes, 16> kBitLanes = lanes_of_patterns<false>();
alignas(32) const std::array<ContrastFlipTables::Lanes, 16> kSignLanes = lanes_of_patterns<true>();

// lanes[r][l] = values[l * stride + r] for r < rows (rows and stride multiples of 4): four flips'
// vectors made one vector of lanes per row, by 4 x 4 transposes in registers.
void transpose_lanes(const double* values, Eigen::Index stride, Eigen::Index rows, ContrastFlipTables::Lanes* lanes) {
#if defined(__AVX__)
  for (Eigen::Index r = 0; r < rows; r += 4) {
    const __m256d a0 = _mm256_loadu_pd(values + r), a1 = _mm256_loadu_pd(values + stride + r);
    const __m256d a2 = _mm256_loadu_pd(values + 2 * stride + r), a3 = _mm256_loadu_pd(values + 3 * stride + r);
    const __m256d low01 = _mm256_unpacklo_pd(a0, a1), high01 = _mm256_unpackhi_pd(a0, a1);  // rows 0, 2 / 1, 3
    const __m256d low23 = _mm256_unpacklo_pd(a2, a3), high23 = _mm256_unpackhi_pd(a2, a3);
    _mm256_storeu_pd(lanes[r].data(), _mm256_permute2f128_pd(low01, low23, 0x20));
    _mm256_storeu_pd(lanes[r + 1].data(), _mm256_permute2f128_pd(high01, high23, 0x20));
    _mm256_storeu_pd(lanes[r + 2].data(), _mm256_permute2f128_pd(low01, low23, 0x31));
    _mm256_storeu_pd(lanes[r + 3].data(), _mm256_permute2f128_pd(high01, high23, 0x31));
  }
#else
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index l = 0; l < ContrastFlipTables::kLanes; ++l) lanes[r][l] = values[l * stride + r];
#endif
}

// Sums over n rows of lanes, with two accumulators (the chain of one is the loop's bound).
ContrastFlipTables::Lanes sum(const ContrastFlipTables::Lanes* values, Eigen::Index n) {
  ContrastFlipTables::Lanes even = ContrastFlipTables::Lanes::Zero(), odd = ContrastFlipTables::Lanes::Zero();
  Eigen::Index i = 0;
  for (; i + 2 <= n; i += 2) even += values[i], odd += values[i + 1];
  if (i < n) even += values[i];
  return even + odd;
}
ContrastFlipTables::Lanes sum_of_squares(const ContrastFlipTables::Lanes* values, Eigen::Index n, const ContrastFlipTables::Lanes& mean) {
  ContrastFlipTables::Lanes even = ContrastFlipTables::Lanes::Zero(), odd = ContrastFlipTables::Lanes::Zero();
  Eigen::Index i = 0;
  for (; i + 2 <= n; i += 2) even += (values[i] - mean).square(), odd += (values[i + 1] - mean).square();
  if (i < n) even += (values[i] - mean).square();
  return even + odd;
}

// 1 / sqrt(norm2) where norm2 > zero, else 0, lane by lane.
ContrastFlipTables::Lanes inverse_norm(const ContrastFlipTables::Lanes& norm2, double zero) {
  const ContrastFlipTables::Lanes inverse = norm2.sqrt().inverse();
#if defined(__AVX__)
  ContrastFlipTables::Lanes out;
  const __m256d positive = _mm256_cmp_pd(_mm256_loadu_pd(norm2.data()), _mm256_set1_pd(zero), _CMP_GT_OQ);
  _mm256_storeu_pd(out.data(), _mm256_and_pd(positive, _mm256_loadu_pd(inverse.data())));
  return out;
#else
  return (norm2 > zero).select(inverse, 0.0);
#endif
}

}  // namespace

void ContrastFlipTables::evaluate(const SignSpan& signs, Eigen::MatrixXd& values) {
  values.resize(3, signs.count);
  const Eigen::Index P = pairs_, n_clean = clean_rows_, R = stride_;
  const double pairs = static_cast<double>(P);
  // kLanes flips at a time, one a vector lane: every step below is a vertical operation on the
  // lanes (no horizontal reductions, no scalar stores read back as vectors). The sums run in
  // position order, so a value differs from flipped_statistics' by the rounding of the order only.
  for (Eigen::Index first = 0; first < signs.count; first += kLanes) {
    const Eigen::Index used = std::min<Eigen::Index>(kLanes, signs.count - first);
    std::array<std::uint64_t, kLanes> word{};
    static_assert(kLanes == 4);  // the pattern tables below
    for (Eigen::Index l = 0; l < kLanes; ++l) {
      const std::uint64_t* words = signs.flip(first + std::min(l, used - 1));  // a short group repeats its last flip
      word[static_cast<std::size_t>(l)] = words[0];                              // N <= 64
      sums_.multiply(words, all_.data() + l * R);  // G s, (G s_{-f})_k for k in fold f, and C s, in one pass
    }
    transpose_lanes(all_.data(), R, R, lanes_.data());
    auto lanes = [&](Eigen::Index row) -> const Lanes& { return lanes_[static_cast<std::size_t>(row)]; };
    // Bit k of the kLanes words as a pattern (lane l: bit l), which picks its lanes from a table
    // (lanes built element by element on the stack and read back as a vector stall the pipeline).
    auto pattern = [&](Eigen::Index k) {
      std::size_t out = 0;
      for (std::size_t l = 0; l < kLanes; ++l) out |= static_cast<std::size_t>((word[l] >> k) & 1u) << l;
      return out;
    };
    auto bits = [&](Eigen::Index k) -> const Lanes& { return kBitLanes[pattern(k)]; };
    for (Eigen::Index i = 0; i < P; ++i) {
      const Lanes& sign = kSignLanes[pattern(order_[static_cast<std::size_t>(i)])];
      sign_[static_cast<std::size_t>(i)] = sign;
      gs_[static_cast<std::size_t>(i)] = sign * lanes(i);     // s_k (G s)_k
      z_[static_cast<std::size_t>(i)] = sign * lanes(P + i);  // s_k (G s_{-f})_k
    }
    const Lanes q = sum(gs_.data(), P);  // s'Gs
    Lanes effect = Lanes::Zero();
    if (P >= 2) {
      Lanes mean = Lanes::Zero();
      for (Eigen::Index f = 0; f < folds_; ++f) {
        const Eigen::Index begin = fold_begin_[static_cast<std::size_t>(f)], end = fold_begin_[static_cast<std::size_t>(f + 1)];
        Lanes own = Lanes::Zero(), outer = Lanes::Zero();  // s_f'(G s)_f and s_f'(G s_{-f})_f
        for (Eigen::Index k = begin; k < end; ++k) own += gs_[static_cast<std::size_t>(k)], outer += z_[static_cast<std::size_t>(k)];
        // |sum_{j not in f} s_j d_j|^2 = s'Gs - 2 s_f'(Gs)_f + s_f' G_ff s_f, s_f' G_ff s_f = own - outer
        const Lanes norm2 = q - own - outer;
        const Lanes inv = inverse_norm(norm2, zero_norm_);
        for (Eigen::Index k = begin; k < end; ++k) mean += (z_[static_cast<std::size_t>(k)] *= inv);
      }
      mean /= pairs;
      const Lanes squares = sum_of_squares(z_.data(), P, mean);
      const Lanes sd = (squares / (pairs - 1)).sqrt();
      for (Eigen::Index l = 0; l < kLanes; ++l) effect[l] = capped_ratio(mean[l], sd[l]);
    }
    Lanes sd_clean = Lanes::Zero();
    if (n_clean >= 2) {
      for (Eigen::Index i = 0; i < n_clean; ++i) cs_[static_cast<std::size_t>(i)] = lanes(2 * P + i);  // C s
      for (const Link& link : links_)  // + (1 - s_k) / 2 (G s)_k
        cs_[static_cast<std::size_t>(link.clean)] +=
            bits(link.pair) * sign_[static_cast<std::size_t>(link.position)] * gs_[static_cast<std::size_t>(link.position)];
      const Lanes mean = sum(cs_.data(), n_clean) / static_cast<double>(n_clean);
      const Lanes squares = sum_of_squares(cs_.data(), n_clean, mean);
      sd_clean = (squares / static_cast<double>(n_clean - 1)).sqrt();
    }
    for (Eigen::Index l = 0; l < used; ++l) {
      values(0, first + l) = trace_ > 0 ? q[l] / (pairs * trace_) : 0.0;
      values(1, first + l) = effect[l];
      values(2, first + l) = capped_ratio(q[l] / pairs, sd_clean[l]);
    }
  }
}

ContrastFlipProducts::ContrastFlipProducts(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C, const std::vector<int>& clean_pair)
    : pairs_(G.rows()), folds_(std::min<Eigen::Index>(kContrastFolds, G.rows())), clean_(C.rows()), trace_(G.trace()) {
  zero_norm_ = 8.0 * static_cast<double>(pairs_) * std::numeric_limits<double>::epsilon() * trace_;
  const std::vector<Eigen::Index> position = fold_order(pairs_, folds_, order_, fold_begin_);
  stacked_.resize(pairs_ + clean_, pairs_);
  for (Eigen::Index j = 0; j < pairs_; ++j) {
    const Eigen::Index k = order_[static_cast<std::size_t>(j)];
    for (Eigen::Index i = 0; i < pairs_; ++i) stacked_(i, j) = G(order_[static_cast<std::size_t>(i)], k);
    stacked_.col(j).tail(clean_) = C.col(k);
  }
  for (std::size_t i = 0; i < clean_pair.size(); ++i)
    if (clean_pair[i] >= 0) links_.push_back({static_cast<Eigen::Index>(i), position[static_cast<std::size_t>(clean_pair[i])]});
}

void ContrastFlipProducts::evaluate(const SignSpan& signs, Eigen::MatrixXd& values) {
  const Eigen::Index P = pairs_, B = signs.count;
  values.resize(3, B);
  signs_.resize(P, B);
  for (Eigen::Index b = 0; b < B; ++b) {
    const std::uint64_t* words = signs.flip(b);
    double* column = signs_.col(b).data();
    for (Eigen::Index i = 0; i < P; ++i) {
      column[i] = sign_of_bit(flipped(words, order_[static_cast<std::size_t>(i)]));
    }
  }
  products_.resize(P + clean_, B);
  products_.noalias() = stacked_ * signs_;
  const auto GS = products_.topRows(P);
  const Eigen::RowVectorXd q = (signs_.array() * GS.array()).colwise().sum();  // s'Gs
  z_.resize(P, B);
  for (Eigen::Index f = 0; f < folds_; ++f) {
    const Eigen::Index begin = fold_begin_[static_cast<std::size_t>(f)], n = fold_begin_[static_cast<std::size_t>(f + 1)] - begin;
    const auto Sf = signs_.middleRows(begin, n);
    const auto GSf = GS.middleRows(begin, n);
    own_.resize(n, B);
    own_.noalias() = stacked_.block(begin, begin, n, n) * Sf;  // the fold's own part of G s
    // |sum_{j not in f} s_j d_j|^2 = s'Gs - 2 s_f'(Gs)_f + s_f' G_ff s_f
    const Eigen::ArrayXXd outside = Sf.array() * (GSf - own_).array();  // s_k (G s_{-f})_k
    const Eigen::ArrayXd norm2 = q.transpose().array() - (Sf.array() * GSf.array()).colwise().sum().transpose() -
                                 outside.colwise().sum().transpose();
    const Eigen::ArrayXd inv = (norm2 > zero_norm_).select(norm2.sqrt().inverse(), 0.0);
    z_.middleRows(begin, n) = (outside.rowwise() * inv.transpose()).matrix();
  }
  // Clean sample i of pair k gains (1 - s_k) / 2 (G s)_k along sum_j s_j d_j.
  auto CS = products_.bottomRows(clean_);
  for (const Link& link : links_)
    CS.row(link.clean).array() += 0.5 * (1.0 - signs_.row(link.position).array()) * GS.row(link.position).array();
  for (Eigen::Index b = 0; b < B; ++b) {
    const double mean = z_.col(b).mean();
    values(0, b) = trace_ > 0 ? q[b] / (static_cast<double>(P) * trace_) : 0.0;
    values(1, b) = capped_ratio(mean, sample_sd(z_.col(b).array(), mean));
    const auto cs = CS.col(b).array();
    values(2, b) = capped_ratio(q[b] / static_cast<double>(P), clean_ >= 2 ? sample_sd(cs, cs.mean()) : 0.0);
  }
}

void LinearFlipTable::evaluate(const SignSpan& signs, Eigen::MatrixXd& values) const {
  values.resize(1, signs.count);
  for (Eigen::Index b = 0; b < signs.count; ++b) table_.multiply(signs.flip(b), &values(0, b));
}

Eigen::MatrixXd sign_matrix(const SignSpan& signs, Eigen::Index n) {
  Eigen::MatrixXd S(n, signs.count);
  for (Eigen::Index b = 0; b < signs.count; ++b)
    for (Eigen::Index k = 0; k < n; ++k) S(k, b) = flipped(signs.flip(b), k) ? -1.0 : 1.0;
  return S;
}

}  // namespace wam::analysis
