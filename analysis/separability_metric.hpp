#pragma once
// The low-dimensional separability metric of one task set at one (layer, timestep):
// contrastive directions -> top-k PCA -> projection -> scaled points -> linear SVM -> mean hinge.
#include <Eigen/Dense>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "pca/top_directions.hpp"
#include "svm/linear_svm.hpp"

namespace wam::analysis {

// How the k-D projected points are scaled before the SVM (hinge loss depends on scale).
enum class PointScaling {
  none,         // raw projections: the loss then grows with residual-stream norms
  rms,          // default: centre, divide by the RMS distance to the centroid (rotation invariant)
  standardize,  // centre, divide each axis by its standard deviation
};
PointScaling parse_point_scaling(const std::string& text);  // throws UsageError naming --scale
const char* point_scaling_name(PointScaling scaling);

struct MetricOptions {
  svm::SvmOptions svm;
  pca::DirectionsOptions pca;
  PointScaling scaling = PointScaling::rms;
};

// One task's slab: n_pos x D and n_neg x D row-major floats and its pairs (pos, neg); optionally
// its contrastive rows pos[p] - neg[n], one per pair, already computed (pairs.size() x D), which
// the sweeps do once per slab for all the sets that share the task.
struct PooledSlab {
  const float* pos = nullptr;
  std::int64_t n_pos = 0;
  const float* neg = nullptr;
  std::int64_t n_neg = 0;
  const std::vector<std::pair<std::int64_t, std::int64_t>>* pairs = nullptr;
  const float* differences = nullptr;
};

// differences (pairs.size() x dim, row-major) = pos[p] - neg[n] for each pair (p, n).
void contrastive_rows(const PooledSlab& set, std::int64_t dim, float* differences);

struct MetricResult {
  svm::SvmResult svm;                        // w, b, objective, mean hinge, accuracy, convergence
  Eigen::VectorXd explained_variance_ratio;  // k
  double cos_pc1_mean_difference = 0.0;
  double scale = 1.0;                        // the points were divided by this (after centring)
  int pca_rank = 0;
  int components = 0;                        // principal directions used: min(k, D)
  std::int64_t n_pairs = 0, n_pos = 0, n_neg = 0;
  Eigen::MatrixXf points;                    // (n_pos + n_neg) x k, as given to the SVM
  std::vector<std::int8_t> labels;           // +1 pos, -1 neg, in the order of `points`
};

// Reusable buffers, so that repeated calls touch no freshly allocated memory.
struct MetricWorkspace {
  std::vector<float> differences;
};

// Thrown when the input holds a non-finite value. Every input value reaches the projections (a
// non-finite coordinate makes each of its point's projections NaN or Inf, even on a zero direction),
// so checking those k numbers per point replaces a scan of all n x D inputs.
struct NonFiniteInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Pools every slab of `sets` (one task, or several tasks pooled together). Throws NonFiniteInput
// (before the SVM) when a value is not finite. A dump narrower than k (D < k) is measured on all
// D of its directions: `components` says how many.
MetricResult measure_separability(const std::vector<PooledSlab>& sets, std::int64_t dim, const MetricOptions& options,
                                  MetricWorkspace& workspace);

}  // namespace wam::analysis
