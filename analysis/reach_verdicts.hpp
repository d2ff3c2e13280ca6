#pragma once
// The open-loop reach of a proposed steer, measured with the model (the package's action_reach,
// written by wamsep.write_reach_table), joined to the activation-only verdicts (docs/method.md,
// "Reach: the verdict with the model at hand"). Where a steer was replayed, ActAdd (the task's own
// vector, or a source's) is steerable only when, beside the consistent contrast, the steer removes
// at least min_reach of the perturbation's action error (the interval's low end) and moves clean
// actions by at most max_clean_change of that error (the interval's high end).
#include <cstdint>
#include <string>
#include <vector>

#include "io/result_table.hpp"

namespace wam::analysis {

struct ReachMeasure {
  std::string model, perturbation, source_task, task;
  int layer = 0;
  std::string timesteps;  // as written ("all" or values joined by ';')
  double gamma = 1;
  std::int64_t pairs = 0;
  double reach = 0, reach_low = 0, reach_high = 0;
  double clean_change = 0, clean_change_low = 0, clean_change_high = 0;
  // The mean action error per pair, where the table gives it. no_action_error: it is 0, the
  // perturbed inputs gave the clean actions, and the six ratios above are 0 (not measured: no steer
  // has an error to remove there, and whatever it moves only adds error).
  bool action_error_known = false, no_action_error = false;
  double action_error = 0;
};

struct ReachOptions {
  double min_reach = 0.5;         // the reach interval's low end must be at least this
  double max_clean_change = 0.5;  // the clean change interval's high end must be at most this
};
// Throws std::invalid_argument naming the field out of range (the CLI checks first).
void check_reach_options(const ReachOptions& options);

// Whether a measured steer passes, and the sentence that says why.
struct ReachTest {
  bool passes = false;
  std::string reason;
};
ReachTest test_reach(const ReachMeasure& measure, const ReachOptions& options);

// The measure of (model, perturbation, source_task, task): the one at `layer` when there is one,
// else the one with the highest reach_low; nullptr when none was measured.
const ReachMeasure* find_reach(const std::vector<ReachMeasure>& measures, const std::string& model, const std::string& perturbation,
                               const std::string& source_task, const std::string& task, int layer);

}  // namespace wam::analysis
