#pragma once
// Steerability from separability: the prediction rule, and the agreement of hinge loss with the
// measured steering gain (the paper's Fig. 7: a negative correlation).
#include <cstdint>
#include <limits>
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
  // The loss's p-value against its own chance level (NaN: unknown) and the pairs behind it (-1: unknown).
  double p_value = std::numeric_limits<double>::quiet_NaN();
  std::int64_t n_pairs = -1;
};

struct Outcome {
  std::string model, perturbation, source_task, target_task;
  double success_unsteered = 0, success_steered = 0;
  double n_trials = 0;  // 0 when not given
};

// The 95 % interval of a measured gain p_s - p_u (steered and unsteered success rates over n_s and
// n_u episodes): Newcombe's (1998) hybrid score interval (his method 10), from the Wilson score
// intervals of the two rates; for independent samples, so conservative for the paired seeds of a
// benchmark. n_s or n_u <= 0: [gain, gain] (no interval known).
struct GainInterval {
  double low = 0, high = 0;
};
inline constexpr double kNormalQuantile975 = 1.959963984540054;
GainInterval gain_interval(double success_steered, double n_steered, double success_unsteered, double n_unsteered,
                           double z = kNormalQuantile975);

// The outcome's own verdict: steerable when the gain is >= threshold and, with n_trials, its
// interval (n_trials episodes each) lies above 0 (issue 29's "gain >= 0.2 with its interval above 0").
bool measured_steerable(const Outcome& outcome, double threshold);

// Whether the outcome leaves room for a gain of `threshold`: 1 - success_unsteered >= threshold.
// Outcomes without it cannot be measured steerable whatever the steer does (the perturbation costs
// too little), so a verdict's agreement there says nothing about the predictor.
bool has_room_to_gain(const Outcome& outcome, double threshold);

// Below this many matched (hinge loss, gain) cases a correlation is reported with a warning beside
// it: one case moves r a lot, and its p-value rests on the t-test's normality assumption.
inline constexpr std::size_t kFewOutcomes = 10;

struct CorrelationReport {
  std::size_t n = 0;
  double pearson_r = 0, spearman_rho = 0;
  // Two-sided p-values of r = 0 and rho = 0: Student's t with n - 2 degrees of freedom on
  // t = r sqrt((n - 2) / (1 - r^2)) (scipy.stats.pearsonr's exact null for r, spearmanr's for rho).
  double pearson_p = 1, spearman_p = 1;
  double slope = 0, intercept = 0;           // gain = intercept + slope * hinge (least squares)
  double loo_rmse = 0, loo_mean_abs = 0;     // leave-one-out prediction error of the line
};

// Pearson, Spearman (average ranks for ties), their p-values, least squares, leave-one-out. Needs
// n >= 3 and some spread in both variables; otherwise throws InputError naming what is missing.
CorrelationReport correlate(const std::vector<double>& hinge, const std::vector<double>& gain);

// What chance could make of a correlation, for beside its numbers: "" when n >= kFewOutcomes and
// Pearson's p <= alpha; otherwise one sentence naming the few cases and / or the p-value.
std::string correlation_caveat(const CorrelationReport& report, double alpha);

std::vector<double> average_ranks(const std::vector<double>& values);

// One model x perturbation x source task with its targets. Predicted steerable only when
//  - every set behind it has at least kFewPairs pairs (else "undetermined (too few pairs)"),
//  - the mean pooled hinge loss from the source to its targets is at or below the threshold, and
//  - it beats chance: its p-value, the largest of its cases' (each loss must beat its own null),
//    has a Benjamini-Hochberg q-value over the groups of the run at or below alpha.
// Otherwise "not steerable" (or "undetermined" without p-values); `reason` says which test failed.
struct GroupPrediction {
  std::string model, perturbation, source_task;
  std::vector<std::string> targets;
  double mean_hinge = 0, max_hinge = 0;
  double p_value = std::numeric_limits<double>::quiet_NaN(), q_value = std::numeric_limits<double>::quiet_NaN();
  std::int64_t min_pairs = -1;
  bool steerable = false;
  std::string verdict, reason;
};
// Groups the cases by (model, perturbation, source_task), keeping first-seen order.
std::vector<GroupPrediction> predict_groups(const std::vector<SteeringCase>& cases, double threshold, double alpha);

}  // namespace wam::analysis
