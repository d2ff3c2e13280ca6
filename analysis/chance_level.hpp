#pragma once
// The permutation null (chance level, p-value) and the held-out loss of one row of the
// separability metric. Internal to analysis: measure_separability calls them.
#include <Eigen/Dense>
#include <cstdint>
#include <utility>
#include <vector>

#include "analysis/random_stream.hpp"
#include "wamsep/separability_metric.hpp"
#include "wamsep/matrix_types.hpp"

namespace wam::analysis {

// The points of one row in the order of MetricResult::points (each set's pos, then each set's neg).
struct RowPoints {
  struct Set {
    std::vector<int> pos, neg;                       // point indices
    std::vector<std::pair<int, int>> pairs;          // (pos, neg) positions within pos and neg
  };
  std::vector<const float*> rows;                    // n rows of `dim` floats
  std::int64_t dim = 0;
  std::vector<std::int8_t> labels;
  std::vector<double> squared_norms;                 // |x_i|^2 per point
  std::vector<Set> sets;
  std::vector<std::pair<int, int>> pairs;            // (pos point, neg point) of every pair, set by set

  bool paired() const;                               // every sample of every set in at most one pair
  // What float32 rounding of the paired samples can put into the d_k: 2^-23 sqrt(sum |x_a|^2 + |x_b|^2).
  double noise_floor(const std::vector<std::pair<int, int>>& pairs) const;
};

// One relabelled copy of a row: new labels and the pairs of the metric on them.
struct Relabelling {
  std::vector<std::int8_t> labels;
  std::vector<std::pair<int, int>> pairs;
};
// Sign flip: pair k swaps its members with probability 1/2. Label permutation: within each set,
// the pos and neg samples are pooled and shuffled; the first |pos| (sorted by point index) become
// the pos samples, and the set's pairs (p, n) pair the p-th new pos with the n-th new neg.
Relabelling relabel(const RowPoints& row, NullKind kind, RandomStream& random);

// Fills null_kind, null_hinge, null_median, null_q05, p_value (and null_labels when asked).
// `scaled_points` are the observed row's points as given to the SVM.
void fill_chance_level(const RowPoints& row, const Eigen::MatrixXd& scaled_points, const MetricOptions& options,
                       std::uint64_t set_key, MetricResult& result);

// Fills cv_hinge, cv_accuracy and cv_fold. `differences` holds the row's d_k, pair by pair.
void fill_held_out_loss(const RowPoints& row, const pca::FloatRowTable& differences, const MetricOptions& options,
                        std::uint64_t set_key, MetricResult& result);

}  // namespace wam::analysis
