// Flat spectra (docs/method.md, "Flat spectra"): pca_gap is the relative gap after the last
// principal direction, a row is flagged exactly where the exact SVD's gap is below 1 / sqrt(P),
// and a flagged row on the matrix-free route reports the loss of the exact SVD's subspace within
// kFlatLossTolerance.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <vector>

#include "analysis/point_scaling.hpp"
#include "wamsep/linear_svm.hpp"
#include "wamsep/separability_metric.hpp"
#include "wamsep/top_directions.hpp"

using namespace wam;

namespace {

// P contrasts in D dimensions: `strong` planted directions (coordinates 0, 1, ...) with standard
// deviations `scales`, a mean shift along coordinate 0, and an isotropic bulk of s.d. `bulk`.
pca::RowMajorMatrixXf planted(int rows, int dim, const std::vector<float>& scales, float bulk, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  pca::RowMajorMatrixXf d(rows, dim);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < dim; ++j) {
      float value = bulk * normal(rng);
      if (j < static_cast<int>(scales.size())) value += scales[static_cast<std::size_t>(j)] * normal(rng) + (j == 0 ? 1.0f : 0.0f);
      d(i, j) = value;
    }
  return d;
}

// The exact relative gap (sigma_k - sigma_k+1) / sigma_k of the uncentred contrasts, by Eigen's BDCSVD in double.
double exact_gap(const pca::RowMajorMatrixXf& d, int k) {
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(d.cast<double>());
  const Eigen::VectorXd& sigma = svd.singularValues();
  return (sigma(k - 1) - sigma(k)) / sigma(k - 1);
}

struct Case {
  int rows, dim;
  std::vector<float> scales;
  float bulk;
};

}  // namespace

TEST_CASE("pca_gap flags exactly the rows whose k-th gap is below 1 / sqrt(P), on every route", "[flat]") {
  using Route = pca::DirectionsOptions::Route;
  // Clear gaps (3 strong directions) and flat bulks (2 strong directions, then noise), on the
  // Gram route (dense and Lanczos), the covariance route and the matrix-free one.
  const std::vector<Case> cases{{30, 64, {3, 2, 1.5f}, 0.1f},    {30, 64, {3, 2}, 0.1f},   {200, 96, {3, 2, 1.5f}, 0.1f},
                                {200, 96, {3, 2}, 0.1f},         {700, 512, {3, 2, 1.5f}, 0.1f}, {700, 512, {3, 2}, 0.1f}};
  int flagged = 0, clear = 0;
  unsigned seed = 11;
  for (const Case& c : cases)
    for (Route route : {Route::by_size, Route::gram, Route::covariance, Route::krylov}) {
      const pca::RowMajorMatrixXf d = planted(c.rows, c.dim, c.scales, c.bulk, seed++);
      pca::DirectionsOptions options;
      options.route = route;
      const pca::Directions got = pca::top_directions(d, options);
      const double exact = exact_gap(d, 3);
      const double threshold = pca::flat_gap_threshold(c.rows);
      INFO("rows " << c.rows << " dim " << c.dim << " strong " << c.scales.size() << " route " << pca::pca_method_name(got.method)
                   << " gap " << got.relative_gap << " exact " << exact << " threshold " << threshold);
      REQUIRE(got.rank == 3);
      // The cases keep the exact gap far from the threshold (the rule decides, not rounding).
      REQUIRE(std::abs(exact - threshold) > 0.2 * threshold);
      // Exact routes: the gap to the eigensolver's accuracy; the matrix-free one from a Ritz value
      // (a lower bound of sigma_4, so an upper bound of the gap: here within 1 %).
      if (got.method == pca::PcaMethod::krylov) {
        CHECK(got.relative_gap >= exact - 1e-9);
        CHECK(got.relative_gap == Approx(exact).epsilon(1e-2));
      } else {
        CHECK(got.relative_gap == Approx(exact).epsilon(1e-7).margin(1e-9));
      }
      CHECK(pca::has_flat_gap(got, c.rows) == (exact < threshold));
      (exact < threshold ? flagged : clear) += 1;
    }
  // Both kinds occur on every size.
  CHECK(flagged == 12);
  CHECK(clear == 12);
}

TEST_CASE("rank below k is a clear gap (1) and rank 0 has none (0); neither is flagged", "[flat]") {
  pca::RowMajorMatrixXf two = planted(40, 32, {3, 2}, 0.0f, 5);  // rank 2: no bulk at all
  const pca::Directions got = pca::top_directions(two);
  REQUIRE(got.rank == 2);
  CHECK(got.relative_gap == 1.0);
  CHECK_FALSE(pca::has_flat_gap(got, 40));
  const pca::Directions zero = pca::top_directions(pca::RowMajorMatrixXf::Zero(10, 8));
  CHECK(zero.rank == 0);
  CHECK(zero.relative_gap == 0.0);
  CHECK_FALSE(pca::has_flat_gap(zero, 10));
}

namespace {

// A paired row: neg ~ N(0, 1) in D dimensions, pos = neg + d with d the planted contrasts.
struct PairedRow {
  std::vector<float> pos, neg;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
};

PairedRow paired(const pca::RowMajorMatrixXf& d, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  PairedRow row;
  for (Eigen::Index i = 0; i < d.rows(); ++i) {
    for (Eigen::Index j = 0; j < d.cols(); ++j) {
      const float x = normal(rng);
      row.neg.push_back(x);
      row.pos.push_back(x + d(i, j));
    }
    row.pairs.emplace_back(i, i);
  }
  return row;
}

// The metric's mean hinge on the exact SVD's top-k subspace: BDCSVD of the contrasts the metric
// forms (pos - neg in float32), every point projected in double, rms scaling, the same SVM.
double exact_subspace_hinge(const PairedRow& row, int dim, const analysis::MetricOptions& options) {
  const auto n = static_cast<Eigen::Index>(row.pairs.size());
  const Eigen::Map<const pca::RowMajorMatrixXf> pos(row.pos.data(), n, dim), neg(row.neg.data(), n, dim);
  const pca::RowMajorMatrixXf d = pos - neg;
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(d.cast<double>(), Eigen::ComputeThinV);
  const Eigen::MatrixXd V = svd.matrixV().leftCols(options.pca.k);
  Eigen::MatrixXd points(2 * n, V.cols());
  points.topRows(n) = pos.cast<double>() * V;
  points.bottomRows(n) = neg.cast<double>() * V;
  const analysis::PointTransform transform = analysis::fit_point_transform(points, options.scaling);
  analysis::apply_point_transform(transform, points);
  Eigen::VectorXd y(2 * n);
  y.head(n).setOnes();
  y.tail(n).setConstant(-1.0);
  return svm::train_linear_svm(points, y, options.svm).mean_hinge;
}

}  // namespace

TEST_CASE("a flagged row on the matrix-free route reports the exact subspace's loss within the tolerance", "[flat]") {
  const int rows = 700, dim = 512;  // 700 pairs: the matrix-free route by size
  analysis::MetricOptions options;
  options.chance.permutations = 0;
  options.chance.contrast_flips = 1;
  int flagged = 0;
  for (unsigned seed : {21u, 22u, 23u}) {
    // 2 strong directions, then a flat bulk: the third direction is not determined by the data.
    const PairedRow row = paired(planted(rows, dim, {0.6f, 0.4f}, 0.1f, seed), seed + 100);
    analysis::MetricWorkspace workspace;
    const analysis::MetricResult got =
        analysis::measure_separability({{row.pos.data(), rows, row.neg.data(), rows, &row.pairs}}, dim, options, workspace, 7);
    const double exact = exact_subspace_hinge(row, dim, options);
    INFO("seed " << seed << " gap " << got.pca_gap << " hinge " << got.svm.mean_hinge << " exact " << exact);
    REQUIRE(got.pca_method == pca::PcaMethod::krylov);
    REQUIRE(got.pca_gap_flat);
    CHECK(std::abs(got.svm.mean_hinge - exact) <= analysis::kFlatLossTolerance);
    flagged += got.pca_gap_flat ? 1 : 0;
  }
  CHECK(flagged == 3);
}
