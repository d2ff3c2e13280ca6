#pragma once
// Rows of paired samples for the paired-contrast tests (test_paired_contrast, test_contrast_flip_tables):
// clean states of a stated spread and perturbed ones offset from them, as float rows.
#include <Eigen/Core>
#include <random>
#include <vector>

#include "wamsep/paired_contrast.hpp"

namespace wam::testing {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Row {
  RowMatrix pos, neg, d;
  std::vector<const float*> contrasts() const {
    std::vector<const float*> rows;
    for (Eigen::Index k = 0; k < d.rows(); ++k) rows.push_back(d.data() + k * d.cols());
    return rows;
  }
  std::vector<const float*> clean() const {
    std::vector<const float*> rows;
    for (Eigen::Index k = 0; k < neg.rows(); ++k) rows.push_back(neg.data() + k * neg.cols());
    return rows;
  }
  std::vector<int> clean_pair() const {  // neg k is pair k's
    std::vector<int> pairs;
    for (int k = 0; k < static_cast<int>(neg.rows()); ++k) pairs.push_back(k);
    return pairs;
  }
  analysis::PairedContrast contrast(std::uint64_t seed, std::uint64_t key, int max_flips = analysis::kDefaultContrastFlips) const {
    return analysis::paired_contrast(contrasts(), clean(), clean_pair(), d.cols(), seed, key, max_flips);
  }
};

// neg: N states of spread `spread`; pos = neg + sign_k offset + noise (independent: pos another
// state of the same spread, plus the offset and noise).
inline Row make_row(int n, int dim, double spread, double offset, double noise, bool random_signs, unsigned seed, bool independent = false) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Row row;
  row.neg.resize(n, dim);
  row.pos.resize(n, dim);
  Eigen::RowVectorXf direction = Eigen::RowVectorXf::Zero(dim);
  direction[0] = 1;
  std::bernoulli_distribution coin;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < dim; ++j) row.neg(k, j) = static_cast<float>(spread) * normal(rng);
    const float sign = random_signs && coin(rng) ? -1.0f : 1.0f;
    for (int j = 0; j < dim; ++j)
      row.pos(k, j) = (independent ? static_cast<float>(spread) * normal(rng) : row.neg(k, j)) + sign * static_cast<float>(offset) * direction[j] + static_cast<float>(noise) * normal(rng);
  }
  row.d = row.pos - row.neg;
  return row;
}

}  // namespace wam::testing
