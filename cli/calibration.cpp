#include "cli/calibration.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <map>
#include <tuple>

#include "cli/text_table.hpp"
#include "io/csv_reader.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {
namespace {

using CaseKey = std::tuple<std::string, std::string, std::string, std::string>;

std::vector<analysis::Outcome> read_outcomes(const std::string& path) {
  const auto csv = io::CsvTable::read(path);
  csv.require({"model", "perturbation", "source_task", "target_task", "success_unsteered", "success_steered"}, "--outcomes");
  std::vector<analysis::Outcome> outcomes;
  for (std::size_t r = 0; r < csv.rows(); ++r)
    outcomes.push_back({csv.text(r, "model"), csv.text(r, "perturbation"), csv.text(r, "source_task"),
                        csv.text(r, "target_task"), csv.number(r, "success_unsteered"), csv.number(r, "success_steered"),
                        csv.has("n_trials") ? csv.number(r, "n_trials") : 0.0});
  return outcomes;
}

CalibrationRow correlation_row(const std::string& model, bool pooled, const std::vector<double>& hinge,
                               const std::vector<double>& gain, double alpha) {
  try {
    const auto report = analysis::correlate(hinge, gain);
    return {model, pooled, report, analysis::correlation_caveat(report, alpha)};
  } catch (const InputError& error) {
    throw InputError(fmt::format("--outcomes: {}{}", pooled ? "" : "model '" + model + "': ", error.what()));
  }
}

io::ResultTable statistics_table(const std::vector<CalibrationRow>& rows) {
  std::vector<std::string> model, caveat;
  std::vector<std::int64_t> n;
  std::vector<bool> pooled;
  std::vector<double> r, r_p, rho, rho_p, intercept, slope, rmse, mae;
  for (const auto& row : rows) {
    const auto& c = row.report;
    model.push_back(row.model), pooled.push_back(row.pooled), n.push_back(static_cast<std::int64_t>(c.n));
    r.push_back(c.pearson_r), r_p.push_back(c.pearson_p), rho.push_back(c.spearman_rho), rho_p.push_back(c.spearman_p);
    intercept.push_back(c.intercept), slope.push_back(c.slope), rmse.push_back(c.loo_rmse), mae.push_back(c.loo_mean_abs);
    caveat.push_back(row.caveat);
  }
  io::ResultTable table;
  table.add("model", "the model ('all' on the pooled row)", model);
  table.add("pooled", "true on the row pooling every model's outcomes", pooled);
  table.add("n", "outcomes in the row", n);
  table.add("pearson_r", "Pearson r between hinge loss and steering gain", r);
  table.add("pearson_p", "two-sided p-value of r (Student's t, n - 2 df)", r_p);
  table.add("spearman_rho", "Spearman rho (average ranks)", rho);
  table.add("spearman_p", "two-sided p-value of rho (Student's t, n - 2 df)", rho_p);
  table.add("intercept", "least squares gain = intercept + slope * hinge: the intercept", intercept);
  table.add("slope", "least squares gain = intercept + slope * hinge: the slope", slope);
  table.add("loo_rmse", "leave-one-out RMSE of the line's gain", rmse);
  table.add("loo_mean_abs_error", "leave-one-out mean absolute error of the line's gain", mae);
  table.add("caveat", "why chance could give this row (few outcomes, p above alpha), else empty", caveat);
  return table;
}

}  // namespace

namespace {

// The agreement of the constant verdict matching most of `n` outcomes (`measured` of them measured
// steerable): the chance level a verdict's `agree` must beat. Where it does not, says so in `caveat`.
double constant_verdict_check(std::size_t agree, std::size_t measured, std::size_t n, const std::string& subset,
                              std::string& caveat) {
  if (n == 0) return 0;
  const std::size_t majority = std::max(measured, n - measured);
  if (agree <= majority) {
    const std::string constant = fmt::format("{}the constant verdict '{}' agrees as often or more ({}/{})", subset,
                                             measured * 2 > n ? "steerable" : "not steerable", majority, n);
    caveat = caveat.empty() ? constant : caveat + "; " + constant;
  }
  return static_cast<double>(majority) / static_cast<double>(n);
}

// `measured`: analysis::measured_steerable of each outcome, what every verdict is scored against.
void calibrate_predictors(const std::vector<analysis::Outcome>& outcomes, const std::vector<bool>& measured,
                          const std::vector<Predictor>& predictors, Calibration& c) {
  std::vector<std::string> name, meaning, caveat;
  std::vector<std::int64_t> n, agree;
  std::vector<double> r, rho, rmse, share, constant;
  std::vector<std::int64_t> measured_count, room_n, room_agree;
  std::vector<double> room_constant;
  std::vector<std::string> fitted_rule;
  std::vector<double> fitted_threshold;
  std::vector<std::int64_t> fitted_agree, task_agree, task_folds, perturbation_agree, perturbation_folds;
  for (const auto& p : predictors) {
    PredictorCalibration row;
    row.name = p.name, row.meaning = p.meaning;
    std::vector<double> values, gains, oriented;
    std::vector<bool> case_measured;
    std::vector<std::string> task_of, perturbation_of;
    for (std::size_t i = 0; i < outcomes.size(); ++i) {
      const auto& o = outcomes[i];
      const auto it = p.cases.find({o.model, o.perturbation, o.source_task, o.target_task});
      if (it == p.cases.end()) continue;
      values.push_back(it->second.value), gains.push_back(o.success_steered - o.success_unsteered);
      oriented.push_back(p.higher_is_steerable ? it->second.value : -it->second.value);
      case_measured.push_back(measured[i]);
      task_of.push_back(o.model + "\n" + o.target_task), perturbation_of.push_back(o.model + "\n" + o.perturbation);
      const bool agrees = it->second.steerable == measured[i];
      row.agree += agrees;
      row.measured += measured[i];
      if (analysis::has_room_to_gain(o, c.gain_threshold)) {
        ++row.room_n;
        row.room_agree += agrees;
        row.room_measured += measured[i];
      }
    }
    row.n = values.size();
    try {
      row.report = analysis::correlate(values, gains);
      row.correlated = true;
      row.caveat = analysis::correlation_caveat(row.report, c.alpha);
    } catch (const InputError& error) {
      row.caveat = error.what();
    }
    row.constant_agreement = constant_verdict_check(row.agree, row.measured, row.n, "", row.caveat);
    row.room_constant_agreement =
        constant_verdict_check(row.room_agree, row.room_measured, row.room_n, "with room to gain, ", row.caveat);
    row.fitted = analysis::fit_threshold(oriented, case_measured);
    row.task_held_out = analysis::held_out_agreement(oriented, case_measured, task_of);
    row.perturbation_held_out = analysis::held_out_agreement(oriented, case_measured, perturbation_of);
    const double threshold = p.higher_is_steerable ? row.fitted.threshold : -row.fitted.threshold;
    fitted_rule.push_back(row.fitted.never ? "never steerable (no threshold agrees more often than the constant verdict)"
                                           : fmt::format("steerable where the value {} {:.6g}", p.higher_is_steerable ? ">=" : "<=",
                                                         threshold));
    fitted_threshold.push_back(row.fitted.never ? 0.0 : threshold);
    fitted_agree.push_back(static_cast<std::int64_t>(row.fitted.agree));
    task_agree.push_back(static_cast<std::int64_t>(row.task_held_out.agree));
    task_folds.push_back(static_cast<std::int64_t>(row.task_held_out.folds));
    perturbation_agree.push_back(static_cast<std::int64_t>(row.perturbation_held_out.agree));
    perturbation_folds.push_back(static_cast<std::int64_t>(row.perturbation_held_out.folds));
    name.push_back(row.name), meaning.push_back(row.meaning), caveat.push_back(row.caveat);
    n.push_back(static_cast<std::int64_t>(row.n)), agree.push_back(static_cast<std::int64_t>(row.agree));
    r.push_back(row.correlated ? row.report.pearson_r : 0.0), rho.push_back(row.correlated ? row.report.spearman_rho : 0.0);
    rmse.push_back(row.correlated ? row.report.loo_rmse : 0.0);
    share.push_back(row.n ? static_cast<double>(row.agree) / static_cast<double>(row.n) : 0.0);
    constant.push_back(row.constant_agreement), measured_count.push_back(static_cast<std::int64_t>(row.measured));
    room_n.push_back(static_cast<std::int64_t>(row.room_n)), room_agree.push_back(static_cast<std::int64_t>(row.room_agree));
    room_constant.push_back(row.room_constant_agreement);
    c.predictors.push_back(std::move(row));
  }
  auto& t = c.predictor_statistics;
  t.add("predictor", "the predictor", name);
  t.add("meaning", "its value and its verdict", meaning);
  t.add("n", "outcomes it has a value for", n);
  t.add("pearson_r", "Pearson r of its value with the gain (0 where undefined: see caveat)", r);
  t.add("spearman_rho", "Spearman rho of its value with the gain", rho);
  t.add("loo_rmse", "leave-one-out RMSE of the least-squares line gain = a + b * value", rmse);
  t.add("agree", "outcomes where its verdict (steerable or not) matches the measured one (measured_steerable)", agree);
  t.add("agreement", "agree / n", share);
  t.add("measured_steerable", "outcomes measured steerable among the n", measured_count);
  t.add("constant_agreement", "the agreement of the constant verdict matching most outcomes: the chance level agreement must beat",
        constant);
  t.add("room_n", "outcomes among the n with room to gain (1 - success_unsteered >= the gain threshold): the only ones "
        "that can be measured steerable", room_n);
  t.add("room_agree", "outcomes among those where the verdict matches the measured one", room_agree);
  t.add("room_constant_agreement", "the constant verdict's agreement on those outcomes (0 where there are none)", room_constant);
  t.add("fitted_rule", "the threshold on the value that agrees most often with the outcomes (fit on all n; ties to the "
        "constant verdict 'not steerable', then to the fewest steerable claims)", fitted_rule);
  t.add("fitted_threshold", "that threshold (0 where the rule is 'never steerable')", fitted_threshold);
  t.add("fitted_agree", "outcomes the fitted rule agrees with (in-sample: an optimistic count)", fitted_agree);
  t.add("task_held_out_agree", "outcomes judged right by the rule fit on the other target tasks' outcomes (of n; 0 with "
        "fewer than 2 tasks)", task_agree);
  t.add("task_folds", "target tasks (one held-out fold each, per model)", task_folds);
  t.add("perturbation_held_out_agree", "outcomes judged right by the rule fit on the other perturbations' outcomes (of n; "
        "0 with fewer than 2 perturbations)", perturbation_agree);
  t.add("perturbation_folds", "perturbations (one held-out fold each, per model)", perturbation_folds);
  t.add("caveat", "why chance could give the correlation, or why there is none; where the constant verdict agrees as "
        "often or more (on all outcomes, or with room to gain); else empty", caveat);
}

// Each predictor's value and verdict beside every outcome ("no value": a case it makes no claim on).
void add_predictor_columns(const std::vector<analysis::Outcome>& outcomes, const std::vector<Predictor>& predictors,
                           io::ResultTable& points) {
  for (const auto& p : predictors) {
    std::vector<double> value;
    std::vector<std::string> verdict;
    for (const auto& o : outcomes) {
      const auto it = p.cases.find({o.model, o.perturbation, o.source_task, o.target_task});
      value.push_back(it == p.cases.end() ? 0.0 : it->second.value);
      verdict.push_back(it == p.cases.end() ? "no value" : it->second.steerable ? "steerable" : "not steerable");
    }
    points.add(p.name + "_value", "the " + p.name + " predictor's value (0 where its verdict is 'no value')", value);
    points.add(p.name + "_verdict", "the " + p.name + " predictor's verdict", verdict);
  }
}

// A held-out agreement as "agree/n (share %)", with the folds whose training outcomes supported no threshold.
std::string held_out_text(const analysis::HeldOutAgreement& held_out) {
  if (held_out.n == 0) return "-";
  return fmt::format("{}/{} ({:.0f} %){}", held_out.agree, held_out.n, 100.0 * static_cast<double>(held_out.agree) / static_cast<double>(held_out.n),
                     held_out.never_folds ? fmt::format(", {} of {} folds 'never'", held_out.never_folds, held_out.folds) : "");
}

}  // namespace

Calibration calibrate(const std::vector<analysis::SteeringCase>& pairs, const std::string& outcomes_path, double alpha,
                      const std::vector<Predictor>& predictors, double gain_threshold) {
  std::map<CaseKey, double> hinge_of;
  for (const auto& c : pairs) hinge_of[{c.model, c.perturbation, c.source_task, c.target_task}] = c.hinge_loss;
  Calibration calibration;
  calibration.outcomes_path = outcomes_path;
  calibration.alpha = alpha;
  std::vector<std::string> model, perturbation, source, target;
  std::vector<double> hinge, unsteered, steered, gain, trials, gain_low, gain_high;
  std::vector<bool> measured;
  std::vector<std::string> model_order;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_model;
  bool has_trials = false;
  calibration.gain_threshold = gain_threshold;
  const auto outcomes = read_outcomes(outcomes_path);
  for (const auto& o : outcomes) {
    const auto it = hinge_of.find({o.model, o.perturbation, o.source_task, o.target_task});
    if (it == hinge_of.end())
      throw InputError(fmt::format("{}: no hinge loss for model '{}', perturbation '{}', {} -> {}", outcomes_path, o.model,
                                   o.perturbation, o.source_task, o.target_task));
    const double g = o.success_steered - o.success_unsteered;
    model.push_back(o.model), perturbation.push_back(o.perturbation), source.push_back(o.source_task), target.push_back(o.target_task);
    hinge.push_back(it->second), unsteered.push_back(o.success_unsteered), steered.push_back(o.success_steered), gain.push_back(g);
    trials.push_back(o.n_trials), has_trials = has_trials || o.n_trials > 0;
    const auto interval = analysis::gain_interval(o.success_steered, o.n_trials, o.success_unsteered, o.n_trials);
    gain_low.push_back(interval.low), gain_high.push_back(interval.high);
    measured.push_back(analysis::measured_steerable(o, gain_threshold));
    if (!by_model.count(o.model)) model_order.push_back(o.model);
    by_model[o.model].first.push_back(it->second);
    by_model[o.model].second.push_back(g);
  }
  if (!predictors.empty()) calibrate_predictors(outcomes, measured, predictors, calibration);
  if (by_model.size() > 1)
    for (const auto& name : model_order) {
      const auto& [h, g] = by_model[name];
      if (h.size() >= 3) calibration.rows.push_back(correlation_row(name, false, h, g, alpha));
    }
  calibration.rows.push_back(correlation_row("all", true, hinge, gain, alpha));
  auto& points = calibration.points;
  points.add("model", "the model", model);
  points.add("perturbation", "the perturbation", perturbation);
  points.add("source_task", "the task whose directions steered", source);
  points.add("target_task", "the task steered", target);
  points.add("hinge_loss", "the pooled hinge loss of source and target (the run's summary)", hinge);
  points.add("success_unsteered", "success rate without steering (from the outcomes file)", unsteered);
  points.add("success_steered", "success rate with steering (from the outcomes file)", steered);
  points.add("gain", "success_steered - success_unsteered", gain);
  if (has_trials) {
    points.add("n_trials", "trials behind each success rate (from the outcomes file)", trials);
    points.add("gain_low", "the gain's 95 % interval, low end (Newcombe's hybrid score interval; gain where n_trials is 0)", gain_low);
    points.add("gain_high", "the gain's 95 % interval, high end", gain_high);
  }
  points.add("measured_steerable",
             has_trials ? "gain >= gain_threshold and its 95 % interval above 0: what each verdict is scored against"
                        : "gain >= gain_threshold (no n_trials: no interval): what each verdict is scored against",
             measured);
  add_predictor_columns(outcomes, predictors, points);
  calibration.statistics = statistics_table(calibration.rows);
  return calibration;
}

std::string calibration_text(const Calibration& calibration, bool markdown) {
  TextTable table({"model", "n", "pearson r", "p (r)", "spearman rho", "p (rho)", "gain = a + b * hinge", "LOO RMSE", "caveat"},
                  {false, true, true, true, true, true, false, true, false});
  for (const auto& row : calibration.rows) {
    const auto& r = row.report;
    table.add_row({row.model, std::to_string(r.n), fmt::format("{:.3f}", r.pearson_r), fmt::format("{:.3g}", r.pearson_p),
                   fmt::format("{:.3f}", r.spearman_rho), fmt::format("{:.3g}", r.spearman_p),
                   fmt::format("{:.4f} + {:.4f} * hinge", r.intercept, r.slope), fmt::format("{:.4f}", r.loo_rmse),
                   row.caveat.empty() ? "-" : row.caveat});
  }
  return fmt::format("hinge loss against steering gain (success_steered - success_unsteered), {} outcomes; p: two-sided, "
                     "Student's t with n - 2 df; a caveat where n < {} or p > {}:\n{}",
                     calibration.points.rows(), analysis::kFewOutcomes, calibration.alpha, table.render(markdown));
}

std::string predictor_calibration_text(const Calibration& calibration, bool markdown) {
  if (calibration.predictors.empty()) return "";
  TextTable table({"predictor", "n", "pearson r", "spearman rho", "LOO RMSE", "verdict agrees", "constant verdict",
                   "with room: agrees", "constant", "fit on other tasks: agrees", "meaning", "caveat"},
                  {false, true, true, true, true, true, true, true, true, true, false, false});
  for (const auto& p : calibration.predictors)
    table.add_row({p.name, std::to_string(p.n), p.correlated ? fmt::format("{:.3f}", p.report.pearson_r) : "-",
                   p.correlated ? fmt::format("{:.3f}", p.report.spearman_rho) : "-",
                   p.correlated ? fmt::format("{:.4f}", p.report.loo_rmse) : "-",
                   fmt::format("{}/{} ({:.0f} %)", p.agree, p.n, p.n ? 100.0 * static_cast<double>(p.agree) / static_cast<double>(p.n) : 0.0),
                   fmt::format("{:.0f} %", 100.0 * p.constant_agreement), fmt::format("{}/{}", p.room_agree, p.room_n),
                   p.room_n ? fmt::format("{:.0f} %", 100.0 * p.room_constant_agreement) : "-", held_out_text(p.task_held_out), p.meaning,
                   p.caveat.empty() ? "-" : p.caveat});
  return fmt::format("every predictor on the same outcomes (a verdict agrees where steerable <=> gain >= {0} and, where the "
                     "outcomes give n_trials, the gain's 95 % interval lies above 0; 'with room': the outcomes where "
                     "1 - success_unsteered >= {0}, the only ones that can be measured steerable; 'fit on other tasks': each target "
                     "task's outcomes judged by the threshold on the value that agrees most often on the other tasks' "
                     "outcomes, the predictor's own threshold set aside):\n{1}",
                     calibration.gain_threshold, table.render(markdown));
}

void add_prediction_outputs(io::OutputSet& set, const std::string& prefix, const io::ResultTable& predictions,
                            const io::Metadata& metadata, const Calibration* calibration, const io::ResultTable* verdicts) {
  if (!calibration && !verdicts) {
    set.csv_and_json(prefix, predictions, metadata);
    return;
  }
  if (!calibration) {
    set.csv(prefix + ".csv", predictions);
    set.csv(prefix + "_verdicts.csv", *verdicts);
    set.json(prefix + ".json", &predictions, metadata, {prefix + ".csv", prefix + "_verdicts.csv"});
    return;
  }
  auto with = metadata;
  with.emplace_back("outcomes", calibration->outcomes_path);
  with.emplace_back("calibration",
                    "hinge loss of each outcome's source and target against gain = success_steered - success_unsteered: "
                    "Pearson r, Spearman rho (average ranks), two-sided p-values (Student's t, n - 2 df), least squares "
                    "gain = intercept + slope * hinge, leave-one-out RMSE and mean absolute error; per model when there "
                    "are several (each with >= 3 outcomes), then pooled (model 'all', pooled true)");
  with.emplace_back("few_outcomes", static_cast<std::int64_t>(analysis::kFewOutcomes));
  set.csv(prefix + ".csv", predictions);
  set.csv(prefix + "_calibration.csv", calibration->statistics);
  set.csv(prefix + "_outcomes.csv", calibration->points);
  std::vector<std::string> files{prefix + ".csv", prefix + "_calibration.csv", prefix + "_outcomes.csv"};
  if (!calibration->predictors.empty()) {
    with.emplace_back("gain_threshold", calibration->gain_threshold);
    set.csv(prefix + "_predictors.csv", calibration->predictor_statistics);
    files.push_back(prefix + "_predictors.csv");
  }
  if (verdicts) {
    set.csv(prefix + "_verdicts.csv", *verdicts);
    files.push_back(prefix + "_verdicts.csv");
  }
  set.json(prefix + ".json", &predictions, with, files, {{"calibration", &calibration->statistics}});
}

}  // namespace wam::cli
