#include "analysis/reach_verdicts.hpp"

#include <fmt/format.h>
#include <stdexcept>

#include "analysis/controller_verdicts.hpp"

namespace wam::analysis {

void check_reach_options(const ReachOptions& o) {
  if (!(o.min_reach >= -1 && o.min_reach <= 1)) throw std::invalid_argument(fmt::format("min_reach: expected [-1, 1], got {}", o.min_reach));
  if (!(o.max_clean_change >= 0)) throw std::invalid_argument(fmt::format("max_clean_change: expected >= 0, got {}", o.max_clean_change));
}

ReachTest test_reach(const ReachMeasure& m, const ReachOptions& o) {
  if (m.no_action_error)
    return {false, fmt::format("replayed on the model ({} pairs, layer {}, gamma {:g}): the perturbed inputs gave the clean inputs' "
                               "actions (action error 0: the perturbation changes the state, not what the model reads), so no steer "
                               "has an error to remove and any it makes only adds one",
                               m.pairs, m.layer, m.gamma)};
  const std::string measured =
      fmt::format("replayed on the model ({} pairs, layer {}, gamma {:g}): reach {:.3f} [{:.3f}, {:.3f}], clean change {:.3f} [{:.3f}, {:.3f}]",
                  m.pairs, m.layer, m.gamma, m.reach, m.reach_low, m.reach_high, m.clean_change, m.clean_change_low, m.clean_change_high);
  if (!(m.reach_low >= o.min_reach))
    return {false, fmt::format("{}: the steer removes too little of the perturbation's action error (low end {:.3f} < {})", measured,
                               m.reach_low, o.min_reach)};
  if (!(m.clean_change_high <= o.max_clean_change))
    return {false, fmt::format("{}: it moves clean actions too far (high end {:.3f} > {} of the action error; a gated steer may "
                               "keep clean inputs untouched)",
                               measured, m.clean_change_high, o.max_clean_change)};
  return {true, fmt::format("{}: reaches the actions (low end >= {}, clean change <= {})", measured, o.min_reach, o.max_clean_change)};
}

const ReachMeasure* find_reach(const std::vector<ReachMeasure>& measures, const std::string& model, const std::string& perturbation,
                               const std::string& source_task, const std::string& task, int layer) {
  const ReachMeasure* best = nullptr;
  for (const auto& m : measures) {
    if (m.model != model || m.perturbation != perturbation || m.source_task != source_task || m.task != task) continue;
    if (m.layer == layer) return &m;
    if (!best || m.reach_low > best->reach_low) best = &m;
  }
  return best;
}

// Declared in controller_verdicts.hpp (it joins these measures to that file's verdicts).
void join_reach(std::vector<ControllerVerdict>& verdicts, const std::vector<ReachMeasure>& measures, const ReachOptions& options) {
  check_reach_options(options);
  constexpr const char* kUnchecked = "; activation-only: check that the steer reaches the actions";
  for (auto& v : verdicts) {
    if (const auto* m = find_reach(measures, v.model, v.perturbation, v.task, v.task, v.actadd_cell.layer)) {
      v.actadd_reach_known = true;
      v.actadd_reach = *m;
      const auto test = test_reach(*m, options);
      if (const auto at = v.actadd_reason.find(kUnchecked); at != std::string::npos) v.actadd_reason.erase(at);
      if (v.actadd && !test.passes) {
        v.actadd = false;
        v.actadd_verdict = "not steerable";
      }
      v.actadd_reason += (v.actadd_activation ? "; " : "; (a consistent contrast is needed first) ") + test.reason;
    }
    if (!v.transfer) continue;
    if (const auto* m = find_reach(measures, v.model, v.perturbation, v.transfer_source, v.task, v.transfer_layer)) {
      v.transfer_reach_known = true;
      v.transfer_reach = *m;
      const auto test = test_reach(*m, options);
      if (!test.passes) v.transfer = false;
      v.transfer_reason += "; " + test.reason;
    }
  }
}

}  // namespace wam::analysis
