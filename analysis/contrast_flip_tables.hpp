#pragma once
// The sign-flip statistics of paired_contrast and contrast_transfer (wamsep/paired_contrast.hpp),
// evaluated straight from the sign words (bit k % 64 of word k / 64 set: s_k = -1) with subset-sum
// tables: for a matrix M whose columns are the pairs, the table holds, for every 4 consecutive pairs
// and each of their 16 sign patterns, the signed sum of those 4 columns; M s is then the sum of
// ceil(N / 4) table rows (a quarter of the multiply-adds of M s, no ±1 matrix, no allocation).
// The pairs are held fold by fold (fold f = pairs f, f + F, ...), so each fold is one block; G s,
// the folds' held-out parts and C s come from one table of 2 N + clean rows (one pass a flip).
//
// ContrastFlipTables evaluates 4 flips at a time, one a vector lane (AVX where the build has it).
// Each flipped value equals flipped_statistics' up to the order of the sums (a few ulps): the flips
// are only compared with the observed statistic, within kContrastTieTolerance (1e-9 relative), so
// the counts, and every p-value, are the same; the observed statistics are computed as before.
#include <Eigen/Core>
#include <Eigen/StdVector>
#include <cstdint>
#include <vector>

namespace wam::analysis {

// Sign vectors held elsewhere: flip b's words are words[b * per_flip, (b + 1) * per_flip).
struct SignSpan {
  const std::uint64_t* words = nullptr;
  Eigen::Index per_flip = 1, count = 0;
  const std::uint64_t* flip(Eigen::Index b) const { return words + b * per_flip; }
};

// A batch of sign vectors: flip b's words are words[b * per_flip, (b + 1) * per_flip).
struct SignWords {
  std::vector<std::uint64_t> words;
  Eigen::Index per_flip = 1, count = 0;
  operator SignSpan() const { return {words.data(), per_flip, count}; }
  // Flips [first, first + n) of the batch.
  SignSpan span(Eigen::Index first, Eigen::Index n) const { return {words.data() + first * per_flip, per_flip, n}; }
};

// Signed sums of 4 columns at a time of a rows x N matrix (see above).
class SubsetSumTable {
 public:
  SubsetSumTable() = default;
  explicit SubsetSumTable(const Eigen::MatrixXd& columns);
  // out[0, rows) = M s for the sign vector in `words`.
  void multiply(const std::uint64_t* words, double* out) const;
  Eigen::Index rows() const { return rows_; }

 private:
  Eigen::Index rows_ = 0, chunks_ = 0;
  std::uint64_t last_mask_ = 15;  // the last chunk's pairs (bits beyond N are ignored)
  std::vector<double> table_;     // (chunk * 16 + pattern) * rows + row
};

// consistency, effect_size and shift_to_spread of each flip, as flipped_statistics computes them,
// from G = D D' and C = X- D'; for N <= kMaxPairs (above it the tables outgrow the caches).
class ContrastFlipTables {
 public:
  static constexpr Eigen::Index kMaxPairs = 64;
  ContrastFlipTables(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C, const std::vector<int>& clean_pair);
  // values: 3 x signs.count.
  void evaluate(const SignSpan& signs, Eigen::MatrixXd& values);
  static constexpr Eigen::Index kLanes = 4;  // flips evaluated together, one a vector lane
  using Lanes = Eigen::Array<double, kLanes, 1>;

 private:
  Eigen::Index pairs_ = 0, folds_ = 0;
  double trace_ = 0, zero_norm_ = 0;
  std::vector<Eigen::Index> order_, fold_begin_;     // order_[i]: the pair at position i
  struct Link {
    Eigen::Index clean, pair, position;  // a clean sample, its pair and the pair's position
  };
  std::vector<Link> links_;
  Eigen::Index clean_rows_ = 0;
  // One table, rows by position: G, G without each fold's own block; then C (one pass a flip)
  SubsetSumTable sums_;
  using LaneValues = std::vector<Lanes, Eigen::aligned_allocator<Lanes>>;
  Eigen::Index stride_ = 0;   // the table's rows, rounded up to a multiple of 4
  std::vector<double> all_;  // flip l's G s, (G s_{-f}), C s at [l * stride_, l * stride_ + rows)
  LaneValues lanes_;         // the same by row, one lane a flip
  LaneValues sign_, gs_, z_, cs_;  // by position (sign_, gs_, z_) and by clean sample (cs_)
};

// The same statistics for N > ContrastFlipTables::kMaxPairs, by matrix products: G (rows and
// columns) and C's columns are held fold by fold once per row, so that a batch of B flips is one
// GEMM, [G; C] S, with S (N x B, +-1, built branch-free from the words) in fold order, the F
// diagonal blocks G_ff S_f, and column-wise reductions; no copy per batch.
class ContrastFlipProducts {
 public:
  ContrastFlipProducts(const Eigen::MatrixXd& G, const Eigen::MatrixXd& C, const std::vector<int>& clean_pair);
  // values: 3 x signs.count.
  void evaluate(const SignSpan& signs, Eigen::MatrixXd& values);

 private:
  Eigen::Index pairs_ = 0, folds_ = 0, clean_ = 0;
  double trace_ = 0, zero_norm_ = 0;
  std::vector<Eigen::Index> order_, fold_begin_;  // order_[i]: the pair at position i
  struct Link {
    Eigen::Index clean, position;  // a clean sample and its pair's position
  };
  std::vector<Link> links_;
  Eigen::MatrixXd stacked_;  // [G; C], rows and columns by position ((N + clean) x N)
  Eigen::MatrixXd signs_, products_, own_;  // S, [G; C] S and one fold's G_ff S_f
  Eigen::MatrixXd z_;                       // the held-out projections, by position
};

// sum_k s_k u_k of each flip (contrast_transfer's statistic).
class LinearFlipTable {
 public:
  explicit LinearFlipTable(const Eigen::VectorXd& u) : table_(Eigen::MatrixXd(u.transpose())) {}
  void evaluate(const SignSpan& signs, Eigen::MatrixXd& values) const;

 private:
  SubsetSumTable table_;
};

// The ±1 matrix (N x count) of the sign words.
Eigen::MatrixXd sign_matrix(const SignSpan& signs, Eigen::Index n);

// A ratio whose denominator (an s.d.) is 0 is capped at 2^23, the float32 resolution of the inputs:
// the s.d. is floored at 2^-23 of the numerator.
double capped_ratio(double numerator, double sd);

}  // namespace wam::analysis
