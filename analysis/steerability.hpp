#pragma once
// Steerability from separability: the prediction rule, and the agreement of hinge loss with the
// measured steering gain (the paper's Fig. 7: a negative correlation).
#include <string>
#include <vector>

namespace wam::analysis {

// A source task's directions are predicted to steer a target task when their pooled hinge loss
// (the target's own loss when source == target) is at or below this threshold; the same
// threshold as the task groups, since both ask whether one direction separates both tasks.
inline constexpr double kDefaultSteerableThreshold = 0.25;

struct SteeringCase {
  std::string model, perturbation, source_task, target_task;
  double hinge_loss = 0;
};

struct Outcome {
  std::string model, perturbation, source_task, target_task;
  double success_unsteered = 0, success_steered = 0;
  double n_trials = 0;  // 0 when not given
};

struct CorrelationReport {
  std::size_t n = 0;
  double pearson_r = 0, spearman_rho = 0;
  double slope = 0, intercept = 0;           // gain = intercept + slope * hinge (least squares)
  double loo_rmse = 0, loo_mean_abs = 0;     // leave-one-out prediction error of the line
};

// Pearson, Spearman (average ranks for ties), least squares, leave-one-out. Needs n >= 3 and
// some spread in both variables; otherwise throws InputError naming what is missing.
CorrelationReport correlate(const std::vector<double>& hinge, const std::vector<double>& gain);

std::vector<double> average_ranks(const std::vector<double>& values);

// One model x perturbation x source task with its targets: predicted steerable when the mean
// pooled hinge loss from the source to its targets is at or below the threshold.
struct GroupPrediction {
  std::string model, perturbation, source_task;
  std::vector<std::string> targets;
  double mean_hinge = 0, max_hinge = 0;
  bool steerable = false;
};
// Groups the cases by (model, perturbation, source_task), keeping first-seen order.
std::vector<GroupPrediction> predict_groups(const std::vector<SteeringCase>& cases, double threshold);

}  // namespace wam::analysis
