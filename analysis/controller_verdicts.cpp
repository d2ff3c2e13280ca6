#include "analysis/controller_verdicts.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>
#include <stdexcept>

#include "analysis/significance.hpp"

namespace wam::analysis {

void check_verdict_options(const VerdictOptions& o) {
  if (!(o.alpha > 0 && o.alpha < 1)) throw std::invalid_argument(fmt::format("alpha: expected (0, 1), got {}", o.alpha));
  if (!(o.min_consistency >= 0 && o.min_consistency <= 1))
    throw std::invalid_argument(fmt::format("min_consistency: expected [0, 1], got {}", o.min_consistency));
  if (!(o.max_residual >= 0 && o.max_residual <= 1))
    throw std::invalid_argument(fmt::format("max_residual: expected [0, 1], got {}", o.max_residual));
  if (!(o.min_explained > 0 && o.min_explained <= 1))
    throw std::invalid_argument(fmt::format("min_explained: expected (0, 1], got {}", o.min_explained));
}

namespace {

std::string cell_name(int layer, double timestep) { return fmt::format("layer {}, t {:g}", layer, timestep); }

VerdictCell make_cell(const MetricResult& r, int layer, double timestep, double hinge_q, double effect_q, double min_explained) {
  VerdictCell c;
  c.layer = layer, c.timestep = timestep;
  c.hinge = r.svm.mean_hinge, c.hinge_q = hinge_q;
  c.consistency = r.contrast.observed.consistency, c.effect_size = r.contrast.observed.effect_size, c.effect_q = effect_q;
  c.shift_to_spread = r.contrast.observed.shift_to_spread, c.norm = r.contrast.mean_norm;
  c.components = static_cast<int>(r.explained_variance_ratio.size());
  double cumulative = 0;
  for (Eigen::Index i = 0; i < r.explained_variance_ratio.size(); ++i) {
    cumulative += r.explained_variance_ratio[i];
    if (cumulative >= min_explained) {
      c.k = static_cast<int>(i + 1);
      break;
    }
  }
  c.explained_at_k = cumulative;
  return c;
}

}  // namespace

std::vector<ControllerVerdict> controller_verdicts(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                                   const PairwiseRun& run, const std::vector<TransferLink>& links,
                                                   const VerdictOptions& options) {
  check_verdict_options(options);
  // q-values over every single-task row of the run: the contrast's consistency, and the hinge's p-value.
  std::vector<double> effect_p, hinge_p;
  bool has_null = false;
  for (std::size_t s = 0; s < run.sets.size(); ++s)
    if (run.sets[s].entries.size() == 1)
      for (const auto& r : run.results.results[s]) {
        effect_p.push_back(r.contrast.p_consistency);
        hinge_p.push_back(r.null_hinge.empty() ? 1.0 : r.p_value);
        has_null = has_null || !r.null_hinge.empty();
      }
  const auto effect_q = benjamini_hochberg(effect_p);
  const auto hinge_q = has_null ? benjamini_hochberg(hinge_p) : std::vector<double>(hinge_p.size(), 1.0);
  std::vector<ControllerVerdict> verdicts;
  std::size_t row = 0;
  for (std::size_t s = 0; s < run.sets.size(); ++s) {
    if (run.sets[s].entries.size() != 1) continue;
    const auto& group = groups[run.sets[s].group];
    const auto& entry = dumps.entries()[run.sets[s].entries.front()];
    const auto& file = dumps.file_of(entry);
    ControllerVerdict v;
    v.model = group.model, v.perturbation = group.perturbation, v.task = entry.task;
    std::vector<VerdictCell> cells;
    std::size_t cell = 0;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions) {
        cells.push_back(make_cell(run.results.results[s][cell++], file.layers[l], file.timesteps[t], hinge_q[row], effect_q[row],
                                  options.min_explained));
        ++row;
      }
    for (const auto& c : cells)
      if (c.hinge_q <= options.alpha || c.effect_q <= options.alpha) v.significant_cells.push_back(c);
    // ActAdd on the task's own contrast.
    for (const auto& c : cells)
      if (c.consistency >= options.min_consistency && c.effect_q <= options.alpha) v.actadd_cells.push_back(c);
    if (!v.actadd_cells.empty()) {
      v.actadd = true;
      v.actadd_cell = *std::max_element(v.actadd_cells.begin(), v.actadd_cells.end(),
                                        [](const VerdictCell& a, const VerdictCell& b) { return a.consistency < b.consistency; });
      const auto& c = v.actadd_cell;
      v.actadd_verdict = "steerable";
      v.actadd_reason = fmt::format("consistent, significant mean contrast at {}: consistency {:.3f} >= {} (q = {:.3g} <= {}), "
                                    "cross-fitted effect size {:.2f}; activation-only: check that the steer reaches the actions",
                                    cell_name(c.layer, c.timestep), c.consistency, options.min_consistency, c.effect_q, options.alpha,
                                    c.effect_size);
    } else {
      const auto best = std::max_element(cells.begin(), cells.end(),
                                         [](const VerdictCell& a, const VerdictCell& b) { return a.consistency < b.consistency; });
      v.actadd_verdict = "not steerable";
      if (best == cells.end()) {
        v.actadd_reason = "no cells";
      } else {
        v.actadd_cell = *best;
        v.actadd_reason =
            best->consistency < options.min_consistency
                ? fmt::format("no fixed vector: the best consistency, {:.3f} at {}, is < {} (the pairs move in different "
                              "directions: random-sign shifts or added variance)",
                              best->consistency, cell_name(best->layer, best->timestep), options.min_consistency)
                : fmt::format("the most consistent cell ({}, consistency {:.3f}) is not distinguishable from chance (consistency q = "
                              "{:.3g} > {})",
                              cell_name(best->layer, best->timestep), best->consistency, best->effect_q, options.alpha);
      }
    }
    // The subspace / WA-LQR route: a significant cell whose contrasts few directions hold.
    const VerdictCell* chosen = nullptr;
    for (const auto& c : v.significant_cells)
      if (c.k > 0 && (!chosen || c.k < chosen->k || (c.k == chosen->k && c.explained_at_k > chosen->explained_at_k))) chosen = &c;
    if (chosen) {
      v.subspace = true;
      v.subspace_cell = *chosen;
      v.subspace_verdict = "steerable";
      v.subspace_reason = fmt::format("k = {} principal directions hold {:.3f} >= {} of the contrasts' energy at {} (hinge q = {:.3g}, "
                                      "consistency q = {:.3g}); no dynamics file read: the linearity WA-LQR assumes is unchecked",
                                      chosen->k, chosen->explained_at_k, options.min_explained, cell_name(chosen->layer, chosen->timestep),
                                      chosen->hinge_q, chosen->effect_q);
    } else if (!v.significant_cells.empty()) {
      const auto best = std::max_element(v.significant_cells.begin(), v.significant_cells.end(),
                                         [](const VerdictCell& a, const VerdictCell& b) { return a.explained_at_k < b.explained_at_k; });
      v.subspace_cell = *best;
      v.subspace_verdict = "undetermined";
      v.subspace_reason = fmt::format("the row's {} directions hold {:.3f} < {} of the contrasts' energy at the best significant cell "
                                      "({}): run `basis` with more components and read explained_variance_cumulative",
                                      best->components, best->explained_at_k, options.min_explained, cell_name(best->layer, best->timestep));
    } else {
      v.subspace_verdict = "not steerable";
      v.subspace_reason = fmt::format("no cell beats chance (hinge or contrast, q <= {})", options.alpha);
      if (!cells.empty()) v.subspace_cell = cells.front();
    }
    verdicts.push_back(std::move(v));
  }
  // Transfer: the best source whose own ActAdd verdict holds and whose vector serves this task.
  for (auto& v : verdicts) {
    const TransferLink* best = nullptr;
    for (const auto& l : links) {
      if (l.model != v.model || l.perturbation != v.perturbation || l.target != v.task || !l.links) continue;
      const auto source = std::find_if(verdicts.begin(), verdicts.end(), [&](const ControllerVerdict& o) {
        return o.model == l.model && o.perturbation == l.perturbation && o.task == l.source;
      });
      if (source == verdicts.end() || !source->actadd) continue;
      if (!best || l.residual < best->residual) best = &l;
    }
    if (best) {
      v.transfer = true;
      v.transfer_source = best->source;
      v.transfer_residual = best->residual, v.transfer_gamma = best->gamma, v.transfer_residual_unit = best->residual_unit;
      v.transfer_layer = best->layer, v.transfer_timestep = best->timestep;
      v.transfer_reason = fmt::format("{}'s vector (itself ActAdd-steerable) at {}: cosine {:.3f} (q = {:.3g}), residual {:.3f} <= {} at "
                                      "gamma* = {:.3f}; at gamma = 1 the residual is {:.3f}",
                                      best->source, cell_name(best->layer, best->timestep), best->cosine, best->q_cosine, best->residual,
                                      options.max_residual, best->gamma, best->residual_unit);
    } else {
      v.transfer_reason = "no other task's vector serves this one (cosine q <= alpha, residual <= the threshold, source steerable)";
    }
  }
  for (auto& v : verdicts) v.actadd_activation = v.actadd, v.transfer_activation = v.transfer;
  return verdicts;
}

namespace {

std::string timesteps_at_layer(const std::vector<VerdictCell>& cells, int layer) {
  std::vector<std::string> out;
  for (const auto& c : cells)
    if (c.layer == layer) out.push_back(fmt::format("{:g}", c.timestep));
  return fmt::format("{}", fmt::join(out, ";"));
}

}  // namespace

io::ResultTable verdict_table(const std::vector<ControllerVerdict>& verdicts) {
  io::ResultTable table;
  auto text = [&](const char* name, const char* description, auto get) {
    std::vector<std::string> values;
    for (const auto& v : verdicts) values.push_back(get(v));
    table.add(name, description, values);
  };
  auto number = [&](const char* name, const char* description, auto get) {
    std::vector<double> values;
    for (const auto& v : verdicts) values.push_back(get(v));
    table.add(name, description, values);
  };
  auto integer = [&](const char* name, const char* description, auto get) {
    std::vector<std::int64_t> values;
    for (const auto& v : verdicts) values.push_back(get(v));
    table.add(name, description, values);
  };
  auto flag = [&](const char* name, const char* description, auto get) {
    std::vector<bool> values;
    for (const auto& v : verdicts) values.push_back(get(v));
    table.add(name, description, values);
  };
  using V = ControllerVerdict;
  text("model", "the model", [](const V& v) { return v.model; });
  text("perturbation", "the perturbation", [](const V& v) { return v.perturbation; });
  text("task", "the target task", [](const V& v) { return v.task; });
  text("actadd_verdict", "open-loop shift with the task's own mean contrast: steerable or not steerable", [](const V& v) { return v.actadd_verdict; });
  flag("actadd_steerable", "true where actadd_verdict is steerable", [](const V& v) { return v.actadd; });
  integer("actadd_layer", "the layer of the best cell (largest consistency among those passing; else overall)",
          [](const V& v) { return std::int64_t{v.actadd_cell.layer}; });
  number("actadd_timestep", "the timestep of that cell", [](const V& v) { return v.actadd_cell.timestep; });
  text("actadd_timesteps", "every timestep at that layer whose cell passes, ';'-joined (none: no cell passes)",
       [](const V& v) {
         const std::string steps = timesteps_at_layer(v.actadd_cells, v.actadd_cell.layer);
         return steps.empty() ? std::string("none") : steps;
       });
  number("contrast_consistency", "contrast_consistency at that cell", [](const V& v) { return v.actadd_cell.consistency; });
  number("contrast_effect_size", "contrast_effect_size at that cell", [](const V& v) { return v.actadd_cell.effect_size; });
  number("contrast_consistency_q", "Benjamini-Hochberg q-value of contrast_p_consistency over every single-task row",
         [](const V& v) { return v.actadd_cell.effect_q; });
  number("contrast_shift_to_spread", "predicted shift of clean inputs under the steer at gamma = 1, in clean-spread units",
         [](const V& v) { return v.actadd_cell.shift_to_spread; });
  number("contrast_norm", "|m| at that cell (the ActAdd vector's norm at gamma = 1)", [](const V& v) { return v.actadd_cell.norm; });
  text("actadd_reason", "why", [](const V& v) { return v.actadd_reason; });
  text("transfer_source", "the task whose vector serves this one best (none: no source serves it)",
       [](const V& v) { return v.transfer_source.empty() ? std::string("none") : v.transfer_source; });
  flag("transfer_steerable", "true where a source's vector serves this task", [](const V& v) { return v.transfer; });
  integer("transfer_layer", "the layer of that link (0 without one)", [](const V& v) { return std::int64_t{v.transfer_layer}; });
  number("transfer_timestep", "the timestep of that link", [](const V& v) { return v.transfer_timestep; });
  number("transfer_residual", "predicted residual |m_target - gamma* m_source| / |m_target| (1 without a source)",
         [](const V& v) { return v.transfer_residual; });
  number("transfer_gamma_star", "the source vector's best scale for this task", [](const V& v) { return v.transfer_gamma; });
  number("transfer_residual_unit_gamma", "the residual at gamma = 1", [](const V& v) { return v.transfer_residual_unit; });
  text("transfer_reason", "why", [](const V& v) { return v.transfer_reason; });
  text("subspace_verdict", "subspace / WA-LQR route: steerable, undetermined (more directions needed) or not steerable",
       [](const V& v) { return v.subspace_verdict; });
  flag("subspace_steerable", "true where subspace_verdict is steerable", [](const V& v) { return v.subspace; });
  integer("subspace_layer", "the layer of the chosen cell", [](const V& v) { return std::int64_t{v.subspace_cell.layer}; });
  number("subspace_timestep", "the timestep of the chosen cell", [](const V& v) { return v.subspace_cell.timestep; });
  integer("subspace_k", "the smallest k whose explained variance reaches the share (0: none within the row's directions)",
          [](const V& v) { return std::int64_t{v.subspace_cell.k}; });
  number("explained_variance_at_k", "the contrasts' energy share the first subspace_k directions hold (all the row's where 0)",
         [](const V& v) { return v.subspace_cell.explained_at_k; });
  text("subspace_reason", "why", [](const V& v) { return v.subspace_reason; });
  flag("actadd_activation_steerable", "the ActAdd (own) verdict from the activations alone, before a replay on the model joined it",
       [](const V& v) { return v.actadd_activation; });
  flag("actadd_reach_measured", "true where a replay of the own steer on the model was given", [](const V& v) { return v.actadd_reach_known; });
  flag("actadd_no_action_error", "true where that replay found no action error (the perturbed inputs gave the clean actions): "
       "the reach columns are 0 there, not measured", [](const V& v) { return v.actadd_reach_known && v.actadd_reach.no_action_error; });
  number("actadd_reach", "that replay's reach: the share of the action error the steer removes (0 where not measured)",
         [](const V& v) { return v.actadd_reach_known ? v.actadd_reach.reach : 0.0; });
  number("actadd_reach_low", "its interval's low end", [](const V& v) { return v.actadd_reach_known ? v.actadd_reach.reach_low : 0.0; });
  number("actadd_clean_change_high", "the clean change interval's high end (clean actions moved, in units of the action error)",
         [](const V& v) { return v.actadd_reach_known ? v.actadd_reach.clean_change_high : 0.0; });
  flag("transfer_activation_steerable", "the transfer verdict from the activations alone", [](const V& v) { return v.transfer_activation; });
  flag("transfer_reach_measured", "true where a replay of the transfer source's steer on this task was given",
       [](const V& v) { return v.transfer_reach_known; });
  number("transfer_reach_low", "that replay's reach interval, low end (0 where not measured)",
         [](const V& v) { return v.transfer_reach_known ? v.transfer_reach.reach_low : 0.0; });
  number("hinge_loss", "the paper's metric at the ActAdd cell", [](const V& v) { return v.actadd_cell.hinge; });
  number("hinge_q", "its Benjamini-Hochberg q-value over every single-task row (1 without a null)", [](const V& v) { return v.actadd_cell.hinge_q; });
  return table;
}

std::string advice_text(const std::vector<ControllerVerdict>& verdicts, const std::vector<TransferGroup>& transfer_groups,
                        const std::vector<TransferLink>& links, const VerdictOptions& options) {
  std::string text;
  for (const auto& v : verdicts) {
    const std::string name = fmt::format("{} / {} / {}", v.model, v.perturbation, v.task);
    if (v.actadd) {
      const auto& c = v.actadd_cell;
      text += fmt::format(
          "- {}: ActAdd at layer {} only, timesteps {} (x += gamma m, m the mean contrast there). gamma = 1 moves the perturbed mean "
          "exactly onto the clean one at that layer; each layer's vector is measured on unsteered activations, so vectors of "
          "several layers stack: measure a second layer's vector with the first applied before adding it. Predicted shift of "
          "clean inputs: {:.2f} clean-spread units (steer only inputs detected as perturbed where that is large).\n",
          name, c.layer, timesteps_at_layer(v.actadd_cells, c.layer), c.shift_to_spread);
      for (const auto& g : transfer_groups)
        if (g.model == v.model && g.perturbation == v.perturbation && g.source == v.task && g.members.size() > 1)
          for (const auto& member : g.members)
            for (const auto& l : links)
              if (l.model == g.model && l.perturbation == g.perturbation && l.source == g.source && l.target == member)
                text += fmt::format("  - serves {}: at layer {}, t {:g} gamma* = {:.2f} leaves a residual {:.2f} of its mean contrast "
                                    "(at gamma = 1: {:.2f})\n",
                                    member, l.layer, l.timestep, l.gamma, l.residual, l.residual_unit);
    } else if (v.transfer) {
      text += fmt::format("- {}: ActAdd with {}'s vector at layer {}, t {:g}, gamma = {:.2f}: predicted residual {:.2f} (at gamma = 1: {:.2f}).\n",
                          name, v.transfer_source, v.transfer_layer, v.transfer_timestep, v.transfer_gamma, v.transfer_residual,
                          v.transfer_residual_unit);
    }
    if (v.subspace) {
      const auto& c = v.subspace_cell;
      text += fmt::format("- {}: subspace / WA-LQR basis of k = {} directions at layer {}, t {:g} (they hold {:.3f} >= {} of the "
                          "pooled contrasts' energy): `wam-separability basis DUMP --perturbations {} --tasks {} --layers {} -k {}`, "
                          "then read its explained_variance_cumulative (unpooled rows can need more){}.\n",
                          name, c.k, c.layer, c.timestep, c.explained_at_k, options.min_explained, v.perturbation, v.task, c.layer, c.k,
                          c.k >= c.components && c.components > 0 ? " (every direction the row measured: check a larger -k)" : "");
    }
    if (!v.actadd && !v.transfer && !v.subspace) {
      if (v.significant_cells.empty()) {
        text += fmt::format("- {}: nothing beats chance at any cell; nothing to steer.\n", name);
      } else {
        std::map<int, std::vector<std::string>> by_layer;
        for (const auto& c : v.significant_cells) by_layer[c.layer].push_back(fmt::format("{:g}", c.timestep));
        std::vector<std::string> parts;
        for (const auto& [layer, steps] : by_layer) parts.push_back(fmt::format("layer {} (t {})", layer, fmt::join(steps, ", ")));
        text += fmt::format("- {}: nothing predicted steerable, but the perturbation is carried at {} (hinge or contrast beats "
                            "chance). {} What would settle it: a steer replayed on the model (does it remove the action error?) "
                            "or measured closed-loop outcomes (an outcomes file).\n",
                            name, fmt::join(parts, ", "), v.actadd_reason);
      }
    }
  }
  return text;
}

}  // namespace wam::analysis
