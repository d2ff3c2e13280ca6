#include "analysis/contrast_flip_tables.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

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
  std::vector<Eigen::Index> position(static_cast<std::size_t>(pairs_));
  for (Eigen::Index f = 0; f < folds_; ++f) {
    fold_begin_.push_back(static_cast<Eigen::Index>(order_.size()));
    for (Eigen::Index k = f; k < pairs_; k += folds_) {
      position[static_cast<std::size_t>(k)] = static_cast<Eigen::Index>(order_.size());
      order_.push_back(k);
    }
  }
  fold_begin_.push_back(pairs_);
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
  all_.resize(static_cast<std::size_t>(stacked.rows()));
  signs_.resize(static_cast<std::size_t>(pairs_));
  z_.resize(static_cast<std::size_t>(pairs_));
  norm2_.resize(static_cast<std::size_t>(folds_));
  inv_.resize(static_cast<std::size_t>(folds_));
}

void ContrastFlipTables::evaluate(const SignSpan& signs, Eigen::MatrixXd& values) {
  values.resize(3, signs.count);
  const Eigen::Index P = pairs_;
  const Eigen::Index n_clean = clean_rows_;
  Values gs(all_.data(), P), out(all_.data() + P, P), cs(all_.data() + 2 * P, n_clean), sign(signs_.data(), P), z(z_.data(), P);
  for (Eigen::Index b = 0; b < signs.count; ++b) {
    const std::uint64_t* words = signs.flip(b);
    const std::uint64_t word = words[0];  // N <= 64
    sums_.multiply(words, all_.data());  // G s, (G s_{-f})_k for k in fold f, and C s, in one pass
    for (Eigen::Index i = 0; i < P; ++i) sign[i] = sign_of_bit((word >> order_[static_cast<std::size_t>(i)]) & 1u);
    gs *= sign;  // s_k (G s)_k
    z = sign * out;  // s_k (G s_{-f})_k
    const double q = gs.sum();  // s'Gs
    double effect = 0;
    if (P >= 2) {
      for (Eigen::Index f = 0; f < folds_; ++f) {
        const Eigen::Index begin = fold_begin_[static_cast<std::size_t>(f)], end = fold_begin_[static_cast<std::size_t>(f + 1)];
        double own = 0, outer = 0;  // s_f'(G s)_f and s_f'(G s_{-f})_f
        for (Eigen::Index k = begin; k < end; ++k) own += gs[k], outer += z[k];
        // |sum_{j not in f} s_j d_j|^2 = s'Gs - 2 s_f'(Gs)_f + s_f' G_ff s_f, s_f' G_ff s_f = own - outer
        norm2_[static_cast<std::size_t>(f)] = q - own - outer;
      }
      const Eigen::Map<Eigen::ArrayXd> norm2(norm2_.data(), folds_);
      Values inv(inv_.data(), folds_);  // held: an ArrayXd here was an allocation per flip
      inv = (norm2 > zero_norm_).select(norm2.sqrt().inverse(), 0.0);
      for (Eigen::Index f = 0; f < folds_; ++f) {
        const Eigen::Index begin = fold_begin_[static_cast<std::size_t>(f)], end = fold_begin_[static_cast<std::size_t>(f + 1)];
        for (Eigen::Index k = begin; k < end; ++k) z[k] *= inv[f];
      }
      const double mean = z.mean();
      effect = capped_ratio(mean, sample_sd(z, mean));
    }
    for (const Link& link : links_)  // C s + (1 - s_k) / 2 (G s)_k
      cs[link.clean] += static_cast<double>((word >> link.pair) & 1u) * sign[link.position] * gs[link.position];
    values(0, b) = trace_ > 0 ? q / (static_cast<double>(P) * trace_) : 0.0;
    values(1, b) = effect;
    values(2, b) = capped_ratio(q / static_cast<double>(P), n_clean >= 2 ? sample_sd(cs, cs.mean()) : 0.0);
  }
}

ContrastFlipProducts::ContrastFlipProducts(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C, const std::vector<int>& clean_pair)
    : pairs_(G.rows()), folds_(std::min<Eigen::Index>(kContrastFolds, G.rows())), clean_(C.rows()), trace_(G.trace()) {
  zero_norm_ = 8.0 * static_cast<double>(pairs_) * std::numeric_limits<double>::epsilon() * trace_;
  std::vector<Eigen::Index> position(static_cast<std::size_t>(pairs_));
  for (Eigen::Index f = 0; f < folds_; ++f) {
    fold_begin_.push_back(static_cast<Eigen::Index>(order_.size()));
    for (Eigen::Index k = f; k < pairs_; k += folds_) {
      position[static_cast<std::size_t>(k)] = static_cast<Eigen::Index>(order_.size());
      order_.push_back(k);
    }
  }
  fold_begin_.push_back(pairs_);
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
      const auto k = static_cast<std::uint64_t>(order_[static_cast<std::size_t>(i)]);
      column[i] = sign_of_bit((words[k / 64] >> (k % 64)) & 1u);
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
