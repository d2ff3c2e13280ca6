#pragma once
// Measured steering outcomes against the hinge losses (paper Fig. 7), for predict --outcomes and
// analyze --outcomes: every outcome matched to the pooled loss of its source and target, and per
// model (when there are several) and pooled, Pearson r and Spearman rho with their p-values, the
// least-squares line and its leave-one-out error, with a caveat where chance could give them.
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "analysis/threshold_fit.hpp"
#include "wamsep/steerability.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

struct CalibrationRow {
  std::string model;  // "all" for the pooled row
  bool pooled = false;
  analysis::CorrelationReport report;
  std::string caveat;  // analysis::correlation_caveat
};

// One predictor of the steering gain for the side-by-side calibration: a value and a verdict per
// (model, perturbation, source_task, target_task); a case it has no value for is left out of its row.
struct CasePrediction {
  double value = 0;
  bool steerable = false;
};
struct Predictor {
  std::string name, meaning;
  std::map<std::tuple<std::string, std::string, std::string, std::string>, CasePrediction> cases;
  bool higher_is_steerable = true;  // the direction a threshold on the value is fit in (the hinge: lower)
};
// Steerable by the outcome: gain >= this (issue 29's "gain >= 0.2").
inline constexpr double kDefaultGainThreshold = 0.2;
struct PredictorCalibration {
  std::string name, meaning;
  analysis::CorrelationReport report;  // value against gain
  std::size_t agree = 0, n = 0;        // verdict == analysis::measured_steerable
  std::size_t measured = 0;            // outcomes measured steerable among the n
  // The agreement of the constant verdict that matches most of the n outcomes (all "not steerable"
  // where few are steerable): the chance level an agreement must beat.
  double constant_agreement = 0;
  // The same on the outcomes with room to gain (analysis::has_room_to_gain): the only ones a
  // verdict can be wrong about in both directions.
  std::size_t room_n = 0, room_agree = 0, room_measured = 0;
  double room_constant_agreement = 0;
  std::string caveat;                  // correlation_caveat, or why no correlation; and the constant's
  bool correlated = false;
  // The threshold the outcomes support (analysis::fit_threshold, on the value oriented by
  // higher_is_steerable), and its agreement on outcomes it was not fit on: each target task's (and
  // each perturbation's) outcomes judged by the threshold fit on the others'.
  analysis::ThresholdFit fitted;
  analysis::HeldOutAgreement task_held_out, perturbation_held_out;
};

struct Calibration {
  std::string outcomes_path;
  double alpha = 0.05;
  std::vector<CalibrationRow> rows;  // per model (several models, >= 3 cases each), then pooled
  // model, perturbation, source_task, target_task, hinge_loss, success_*, gain[, n_trials, gain_low, gain_high],
  // measured_steerable, and each predictor's <name>_value and <name>_verdict
  io::ResultTable points;
  io::ResultTable statistics;        // one row per CalibrationRow
  // Every predictor side by side on the same outcomes (empty without predictors).
  double gain_threshold = kDefaultGainThreshold;
  std::vector<PredictorCalibration> predictors;
  io::ResultTable predictor_statistics;
};

// `pairs`: the hinge loss of every (model, perturbation, source, target) of the run. Throws
// InputError naming the outcomes file for an outcome without a hinge loss, or too few outcomes.
Calibration calibrate(const std::vector<analysis::SteeringCase>& pairs, const std::string& outcomes_path, double alpha,
                      const std::vector<Predictor>& predictors = {}, double gain_threshold = kDefaultGainThreshold);
// The predictors' table as text (empty without predictors).
std::string predictor_calibration_text(const Calibration& calibration, bool markdown);

// The statistics as an aligned (or Markdown) table under a line saying what was correlated.
std::string calibration_text(const Calibration& calibration, bool markdown);

// PREFIX.csv and PREFIX.json (the predictions; with a calibration, the JSON also holds its
// statistics under "calibration"), and with one PREFIX_calibration.csv (statistics) and
// PREFIX_outcomes.csv (the matched points); with `verdicts`, PREFIX_verdicts.csv (the verdicts per
// controller), which the JSON describes too. The tables must outlive the set's write().
void add_prediction_outputs(io::OutputSet& set, const std::string& prefix, const io::ResultTable& predictions,
                            const io::Metadata& metadata, const Calibration* calibration,
                            const io::ResultTable* verdicts = nullptr);

}  // namespace wam::cli
