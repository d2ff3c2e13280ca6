#pragma once
// The low-dimensional separability metric of one task set at one (layer, timestep):
// contrastive directions -> top-k PCA -> projection -> scaled points -> linear SVM -> mean hinge.
#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "wamsep/paired_contrast.hpp"
#include "wamsep/top_directions.hpp"
#include "wamsep/linear_svm.hpp"

namespace wam::analysis {

// How the k-D projected points are scaled before the SVM (hinge loss depends on scale).
enum class PointScaling {
  none,         // raw projections: the loss then grows with residual-stream norms
  rms,          // default: centre, divide by the RMS distance to the centroid (rotation invariant)
  standardize,  // centre, divide each axis by its standard deviation
};
PointScaling parse_point_scaling(const std::string& text);  // throws ParameterError (Parameter::metric_scaling)
const char* point_scaling_name(PointScaling scaling);

// The chance level of a row (README.md, "Chance level"): the whole metric re-run on K relabelled
// copies of the row. Paired sets (every sample in at most one pair) swap pos and neg inside a random
// subset of pairs (a sign flip of d_k); other sets permute the labels within each task.
enum class NullKind { sign_flip, label_permutation };
const char* null_kind_name(NullKind kind);

// 100 permutations resolve p-values down to 1/101, enough for a Benjamini-Hochberg cut at 0.05 over
// the ~55 tasks and pairs of a grouping (at 50, 21 significant sets of 55 would not pass), and cost
// about 6-7x the plain sweep at paper scale (bench/permutation_bench.py).
inline constexpr int kDefaultPermutations = 100;
inline constexpr std::uint64_t kDefaultSeed = 20260101;

struct ChanceOptions {
  int permutations = kDefaultPermutations;  // K; 0: no null
  int cv_folds = 0;                         // F-fold held-out loss over pairs; 0: none
  std::uint64_t seed = kDefaultSeed;
  bool keep_null_labels = false;            // keep every permutation's labels (MetricResult::null_labels)
  // The most sign flips of the paired-contrast p-values' sequential scheme (wamsep/paired_contrast.hpp).
  int contrast_flips = kDefaultContrastFlips;
};

struct MetricOptions {
  svm::SvmOptions svm;
  pca::DirectionsOptions pca;
  PointScaling scaling = PointScaling::rms;
  ChanceOptions chance;
  // A sweep whose slab buffers and per-thread workspaces need more bytes than this stops before
  // any read, naming the largest slab and what it needs (ParameterError); 0: no bound.
  std::uint64_t memory_bytes = 0;
};

// The loss certificate of rows whose last principal direction has a flat gap (pca::has_flat_gap;
// docs/method.md, "Flat spectra"): on the matrix-free route the eigensolver stops there only once
// its residuals bound the change of the mean hinge loss, against the exact top-k subspace's, below
// this (rms and none scaling; standardize is not rotation invariant and keeps the residual
// certificate alone).
inline constexpr double kFlatLossTolerance = 1e-4;

// The ranges check_metric_options holds MetricOptions to (svm.C: (0, svm::kMaxExactC]).
inline constexpr int kMaxComponents = 16;         // pca.k: 1 to 16
inline constexpr double kMaxSvmTolerance = 0.1;   // svm.tolerance: (0, 0.1]
inline constexpr int kMaxPermutations = 100000;   // chance.permutations: 0 to 100000
inline constexpr int kMaxCvFolds = 100;           // chance.cv_folds: 0 (none) or 2 to 100

// liblinear's check_parameter for the metric: throws ParameterError (wamsep/error.hpp) naming the
// first field of `options` out of range: svm.C, pca.k, svm.tolerance, svm.max_iterations (>= 1),
// chance.permutations, chance.cv_folds, scaling (a PointScaling value). NaN and inf are out of
// every range. measure_separability and run_metric_sweep call it first; a caller may call it to
// refuse options before it reads anything.
void check_metric_options(const MetricOptions& options);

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
  pca::PcaMethod pca_method = pca::PcaMethod::gram;  // how the directions were computed
  double pca_gap = 0.0;                      // pca::Directions::relative_gap (column pca_gap)
  bool pca_gap_flat = false;                 // pca::has_flat_gap: the last direction is not determined by the data
  std::int64_t n_pairs = 0, n_pos = 0, n_neg = 0;
  Eigen::MatrixXf points;                    // (n_pos + n_neg) x components, as given to the SVM
  std::vector<std::int8_t> labels;           // +1 pos, -1 neg, in the order of `points`

  // The chance level (options.chance.permutations > 0; NaN otherwise).
  NullKind null_kind = NullKind::sign_flip;
  std::vector<double> null_hinge;            // K: the metric on each relabelled copy, in permutation order
  double null_median = std::numeric_limits<double>::quiet_NaN();
  double null_q05 = std::numeric_limits<double>::quiet_NaN();
  double p_value = std::numeric_limits<double>::quiet_NaN();  // (1 + #{null <= observed}) / (K + 1)
  std::vector<std::int8_t> null_labels;      // K x (n_pos + n_neg) when kept
  // The held-out loss (options.chance.cv_folds > 0; NaN otherwise or with fewer than 2 pairs).
  double cv_hinge = std::numeric_limits<double>::quiet_NaN();
  double cv_accuracy = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::int8_t> cv_fold;          // per point, in the order of `points`
  // The paired-contrast statistics of the row's pairs (always computed; wamsep/paired_contrast.hpp).
  PairedContrast contrast;
  // A row of two tasks pooled (a, b): how a's mean contrast serves b ([0]) and b's serves a ([1]).
  std::vector<ContrastTransfer> transfers;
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

// Pools every slab of `sets` (one task, or several tasks pooled together). Throws ParameterError
// when check_metric_options refuses `options`, and NonFiniteInput (before the SVM) when a value is
// not finite. The points are projected on the numerically real principal directions only
// (`components` = `pca_rank` <= k): a direction counts when its singular value exceeds both the
// double-precision threshold of pca::top_directions and 2^-23 times the norm of the paired samples
// (what float32 rounding of the inputs can produce). `set_key` names the task set in the random
// streams of the null and the folds (stream_key of its names), so that every (layer, timestep) of a
// set sees the same flips and folds.
MetricResult measure_separability(const std::vector<PooledSlab>& sets, std::int64_t dim, const MetricOptions& options,
                                  MetricWorkspace& workspace, std::uint64_t set_key = 0);

}  // namespace wam::analysis
