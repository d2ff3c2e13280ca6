// The metric on one row: rank-deficient contrast sets are measured in their real subspace (never
// on coordinate axes), and the chance level is what the permutation null defines.
#include <catch2/catch.hpp>
#include <random>
#include <vector>

#include "analysis/chance_level.hpp"
#include "wamsep/separability_metric.hpp"
#include "wamsep/top_directions.hpp"
#include "wamsep/linear_svm.hpp"

using namespace wam;

namespace {

struct Row {
  std::vector<float> pos, neg;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
};

// N pairs in D dimensions: unit noise plus 3 massive coordinates (s.d. 100, as real DiTs have),
// neg = pos - shift in float32: the d_k are the shift up to float32 rounding of the samples, which
// on the massive coordinates (~100 * 2^-24) spans directions of its own.
Row exact_shift(int n, int dim, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Row row;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dim; ++j) {
      const float x = normal(rng) * (j < 3 ? 100.0f : 1.0f);
      const float shift = 0.08f;  // along (1, ..., 1) / sqrt(D): it touches the massive coordinates too
      row.pos.push_back(x);
      row.neg.push_back(x - shift);
    }
    row.pairs.emplace_back(i, i);
  }
  return row;
}

analysis::MetricResult measure(const Row& row, int dim, const analysis::MetricOptions& options = {}) {
  analysis::MetricWorkspace workspace;
  const auto n = static_cast<std::int64_t>(row.pairs.size());
  return analysis::measure_separability({{row.pos.data(), n, row.neg.data(), n, &row.pairs}}, dim, options, workspace, 7);
}

}  // namespace

TEST_CASE("an exact shift is measured on its one real direction, not on massive coordinate axes", "[metric]") {
  const int n = 20, dim = 64;
  const Row row = exact_shift(n, dim, 3);
  // Without the float32 noise floor the rounding of the massive coordinates counts as rank 3.
  std::vector<float> d(row.pos.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = row.pos[i] - row.neg[i];
  const pca::RowMajorMatrixXf d_rows = Eigen::Map<const pca::RowMajorMatrixXf>(d.data(), n, dim);
  CHECK(pca::top_directions(d_rows).rank == 3);
  const auto result = measure(row, dim);
  CHECK(result.pca_rank == 1);
  CHECK(result.components == 1);
  REQUIRE(result.points.cols() == 1);
  // The same SVM on the 1-D projections onto the shift direction, RMS-scaled: the estimated
  // direction is off by the rounding (~1e-5), which moves the projections by ~1e-3 of their spread.
  Eigen::MatrixXd x(2 * n, 1);
  Eigen::VectorXd y(2 * n);
  for (int i = 0; i < n; ++i) {
    double p = 0, q = 0;
    for (int j = 0; j < dim; ++j) p += row.pos[static_cast<std::size_t>(i * dim + j)], q += row.neg[static_cast<std::size_t>(i * dim + j)];
    x(i, 0) = p, y[i] = 1;
    x(n + i, 0) = q, y[n + i] = -1;
  }
  x.array() -= x.mean();
  x /= std::sqrt(x.squaredNorm() / (2.0 * n));
  const auto reference = svm::train_linear_svm(x, y);
  CHECK(result.svm.mean_hinge == Approx(reference.mean_hinge).margin(1e-2));
  CHECK(result.explained_variance_ratio.size() == 3);
  CHECK(result.explained_variance_ratio[1] == 0.0);
}

TEST_CASE("fewer pairs than components: the SVM runs in the span of the d_k", "[metric]") {
  const int dim = 32;
  Row row = exact_shift(2, dim, 5);
  row.neg[3] += 1.0f;  // the two d_k now differ: rank 2
  const auto result = measure(row, dim);
  CHECK(result.pca_rank == 2);
  CHECK(result.components == 2);
  CHECK(result.points.cols() == 2);
  CHECK(result.svm.w.size() == 2);
}

TEST_CASE("identical pos and neg (all d_k = 0): rank 0, a bias-only SVM, and a finite chance level", "[metric]") {
  const int dim = 16;
  Row row = exact_shift(12, dim, 9);
  row.neg = row.pos;
  const auto result = measure(row, dim);
  CHECK(result.pca_rank == 0);
  CHECK(result.points.cols() == 0);
  CHECK(result.svm.mean_hinge == Approx(1.0));
  REQUIRE(result.null_hinge.size() == static_cast<std::size_t>(analysis::kDefaultPermutations));
  CHECK(result.p_value == 1.0);  // every relabelling is as good (as bad) as the observed labels
}

TEST_CASE("the sign-flip null on the observed points equals the whole metric re-run on flipped pairs", "[metric]") {
  // The shortcut of the default (uncentred PCA): a flip leaves the subspace alone. Check it against
  // measure_separability run on the flipped data itself, permutation by permutation.
  const int n = 15, dim = 48;
  Row row = exact_shift(n, dim, 11);
  std::mt19937 rng(4);
  std::normal_distribution<float> normal;
  for (auto& v : row.neg) v += 0.5f * normal(rng);
  analysis::MetricOptions options;
  options.chance.permutations = 12;
  options.chance.keep_null_labels = true;
  const auto result = measure(row, dim, options);
  REQUIRE(result.null_kind == analysis::NullKind::sign_flip);
  analysis::MetricOptions plain;
  plain.chance.permutations = 0;
  for (int j = 0; j < options.chance.permutations; ++j) {
    Row flipped = row;
    for (int i = 0; i < n; ++i)
      if (result.null_labels[static_cast<std::size_t>(j * 2 * n + i)] < 0)  // pos sample i now labelled neg: swapped
        for (int c = 0; c < dim; ++c)
          std::swap(flipped.pos[static_cast<std::size_t>(i * dim + c)], flipped.neg[static_cast<std::size_t>(i * dim + c)]);
    INFO("permutation " << j);
    CHECK(measure(flipped, dim, plain).svm.mean_hinge == Approx(result.null_hinge[static_cast<std::size_t>(j)]).margin(1e-6));
  }
  // And with centred PCA the Gram-matrix route gives the same as re-running on the flipped data.
  options.pca.center = plain.pca.center = true;
  const auto centred = measure(row, dim, options);
  for (int j = 0; j < options.chance.permutations; ++j) {
    Row flipped = row;
    for (int i = 0; i < n; ++i)
      if (centred.null_labels[static_cast<std::size_t>(j * 2 * n + i)] < 0)
        for (int c = 0; c < dim; ++c)
          std::swap(flipped.pos[static_cast<std::size_t>(i * dim + c)], flipped.neg[static_cast<std::size_t>(i * dim + c)]);
    INFO("centred, permutation " << j);
    CHECK(measure(flipped, dim, plain).svm.mean_hinge == Approx(centred.null_hinge[static_cast<std::size_t>(j)]).margin(1e-6));
  }
}
