#include "wamsep/metric_sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>
#include <set>
#include <stdexcept>

#include "analysis/axis_selection.hpp"
#include "analysis/metric_sweep_plan.hpp"
#include "analysis/pairing.hpp"
#include "analysis/random_stream.hpp"
#include "analysis/slab_buffer.hpp"
#include "analysis/slab_pipeline.hpp"
#include "analysis/work_split.hpp"
#include "analysis/sweep_memory.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {
std::vector<TaskGroup> select_task_groups(const io::DumpSet& dumps, const SweepSelection& selection) {
  if (!selection.timesteps.empty() && !selection.timestep_indices.empty())
    throw ParameterError(Parameter::selection_timestep_indices, "give either timestep values or timestep indices, not both");
  std::vector<TaskGroup> groups;
  std::map<std::pair<std::string, std::string>, std::size_t> index;
  std::set<std::string> perturbations_seen, tasks_seen;
  for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
    const auto& entry = dumps.entries()[i];
    perturbations_seen.insert(entry.perturbation);
    tasks_seen.insert(entry.task);
    const auto keep = [](const std::vector<std::string>& wanted, const std::string& name) {
      return wanted.empty() || std::find(wanted.begin(), wanted.end(), name) != wanted.end();
    };
    if (!keep(selection.perturbations, entry.perturbation) || !keep(selection.tasks, entry.task)) continue;
    auto [it, inserted] = index.emplace(std::make_pair(entry.model, entry.perturbation), groups.size());
    if (inserted) {
      const auto& file = dumps.file_of(entry);
      TaskGroup group{entry.model, entry.perturbation, {}, {}, {}, {}, {}};
      group.layer_positions = layer_positions(file.layers, selection.layers, Parameter::selection_layers, file.path);
      group.timestep_positions = selection.timestep_indices.empty()
                                     ? timestep_positions(file.timesteps, selection.timesteps, file.path)
                                     : timestep_index_positions(file.timesteps.size(), selection.timestep_indices, file.path);
      groups.push_back(group);
    }
    groups[it->second].entries.push_back(i);
  }
  for (const auto& name : selection.perturbations)
    if (!perturbations_seen.count(name))
      throw ParameterError(Parameter::selection_perturbations,
                           fmt::format("'{}' is not in the dump (it holds {})", name, fmt::join(perturbations_seen, ", ")));
  for (const auto& name : selection.tasks)
    if (!tasks_seen.count(name))
      throw ParameterError(Parameter::selection_tasks,
                           fmt::format("'{}' is not in the dump (it holds {})", name, fmt::join(tasks_seen, ", ")));
  return groups;
}

std::vector<TaskSet> single_task_sets(const std::vector<TaskGroup>& groups) {
  std::vector<TaskSet> sets;
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (std::size_t e : groups[g].entries) sets.push_back({g, {e}});
  return sets;
}

namespace {

// New index of every sample once the dropped ones are removed (-1 for a dropped one).
std::vector<std::int64_t> renumbering(std::int64_t n, const std::vector<std::int64_t>& dropped) {
  std::vector<std::int64_t> index(static_cast<std::size_t>(n), 0);
  for (std::int64_t d : dropped) index[static_cast<std::size_t>(d)] = -1;
  std::int64_t next = 0;
  for (auto& i : index) i = i < 0 ? -1 : next++;
  return index;
}

UsedSamples used_samples(const io::TaskEntry& entry, const std::vector<std::int64_t>& dropped_pos,
                         const std::vector<std::int64_t>& dropped_neg) {
  UsedSamples used{entry.n_pos - static_cast<std::int64_t>(dropped_pos.size()),
                   entry.n_neg - static_cast<std::int64_t>(dropped_neg.size()), &dropped_pos, &dropped_neg, {}};
  const auto pos = renumbering(entry.n_pos, dropped_pos), neg = renumbering(entry.n_neg, dropped_neg);
  for (const auto& [p, n] : contrast_pairs(entry).pairs)
    if (pos[static_cast<std::size_t>(p)] >= 0 && neg[static_cast<std::size_t>(n)] >= 0)
      used.pairs.emplace_back(pos[static_cast<std::size_t>(p)], neg[static_cast<std::size_t>(n)]);
  return used;
}

// Moves the kept rows of an n x dim block together, in order.
void compact_rows(float* rows, std::int64_t n, std::int64_t dim, const std::vector<std::int64_t>& dropped) {
  if (dropped.empty()) return;
  std::int64_t kept = 0;
  std::size_t next_dropped = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    if (next_dropped < dropped.size() && dropped[next_dropped] == i) {
      ++next_dropped;
      continue;
    }
    if (kept != i) std::memmove(rows + kept * dim, rows + i * dim, sizeof(float) * static_cast<std::size_t>(dim));
    ++kept;
  }
}

SlabLayout layout_of(const io::DumpSet& dumps, const std::vector<std::size_t>& entries,
                     const std::vector<UsedSamples>& used, const std::vector<int>& uses) {
  SlabLayout layout;
  layout.pos_offset.assign(dumps.entries().size(), 0);
  layout.neg_offset.assign(dumps.entries().size(), 0);
  layout.differences_offset.assign(dumps.entries().size(), 0);
  layout.shared.assign(dumps.entries().size(), 0);
  for (std::size_t e : entries) {
    const auto& entry = dumps.entries()[e];
    layout.pos_offset[e] = layout.floats;
    layout.floats += static_cast<std::size_t>(entry.n_pos * entry.dim);
    layout.neg_offset[e] = layout.floats;
    layout.floats += static_cast<std::size_t>(entry.n_neg * entry.dim);
    layout.shared[e] = uses[e] > 1;
    layout.differences_offset[e] = layout.floats;
    if (layout.shared[e]) layout.floats += used[e].pairs.size() * static_cast<std::size_t>(entry.dim);
  }
  return layout;
}

PooledSlab pooled_slab(const SlabLayout& layout, const UsedSamples& used, std::size_t entry, const float* base) {
  return {base + layout.pos_offset[entry], used.n_pos, base + layout.neg_offset[entry], used.n_neg, &used.pairs,
          layout.shared[entry] ? base + layout.differences_offset[entry] : nullptr};
}

// Non-finite values are not scanned for here: measure_separability detects them from the
// projections, and report_non_finite then names the value as the reader would have.
void read_slab(const io::DumpSet& dumps, const std::vector<std::size_t>& entries, const SlabLayout& layout,
               const std::vector<UsedSamples>& used, std::pair<int, int> slab, float* base) {
  for (std::size_t e : entries) {
    const auto& entry = dumps.entries()[e];
    dumps.read_pooled(e, io::Side::pos, slab.first, slab.second, base + layout.pos_offset[e],
                      io::DumpSet::FiniteCheck::deferred);
    dumps.read_pooled(e, io::Side::neg, slab.first, slab.second, base + layout.neg_offset[e],
                      io::DumpSet::FiniteCheck::deferred);
    compact_rows(base + layout.pos_offset[e], entry.n_pos, entry.dim, *used[e].dropped_pos);
    compact_rows(base + layout.neg_offset[e], entry.n_neg, entry.dim, *used[e].dropped_neg);
    if (layout.shared[e])  // once per slab for every set that pools the task, while the rows are in cache
      contrastive_rows(pooled_slab(layout, used[e], e, base), entry.dim, base + layout.differences_offset[e]);
  }
}

[[noreturn]] void report_non_finite(const io::DumpSet& dumps, const std::vector<std::size_t>& entries,
                                    const SlabLayout& layout, std::pair<int, int> slab, const float* base,
                                    const NonFiniteInput& detected) {
  // Sample numbers in the message are the dump's: rows are only compacted where samples were dropped,
  // and dropped samples were chosen to leave every remaining value finite.
  for (std::size_t e : entries) {
    dumps.require_finite_pooled(e, io::Side::pos, slab.first, slab.second, base + layout.pos_offset[e]);
    dumps.require_finite_pooled(e, io::Side::neg, slab.first, slab.second, base + layout.neg_offset[e]);
  }
  throw std::logic_error(fmt::format("separability: {} although every input value is finite", detected.what()));
}

// The samples and pairs of every entry of the groups that the sweep uses (what drop_non_finite_samples left).
std::vector<UsedSamples> used_samples_of(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups) {
  static const std::vector<std::int64_t> none;
  std::vector<UsedSamples> used(dumps.entries().size());
  for (const auto& group : groups)
    for (std::size_t i = 0; i < group.entries.size(); ++i) {
      const std::size_t e = group.entries[i];
      used[e] = used_samples(dumps.entries()[e], i < group.dropped_pos.size() ? group.dropped_pos[i] : none,
                             i < group.dropped_neg.size() ? group.dropped_neg[i] : none);
    }
  return used;
}

// A held-out loss needs two pairs in every set (after drop_non_finite_samples): says so before any read.
void require_held_out_pairs(const io::DumpSet& dumps, const std::vector<TaskSet>& sets, const std::vector<UsedSamples>& used,
                            int cv_folds) {
  for (const auto& set : sets) {
    std::size_t pairs = 0;
    for (std::size_t e : set.entries) pairs += used[e].pairs.size();
    if (pairs < 2) {
      const auto& entry = dumps.entries()[set.entries.front()];
      throw InputError(fmt::format("{}: {}: {} pair{} to use; the held-out loss ({} = {}) needs at least 2",
                                   dumps.file_of(entry).path, entry.group_path, pairs, pairs == 1 ? "" : "s",
                                   parameter_name(Parameter::metric_cv_folds), cv_folds));
    }
  }
}

// The random streams of a set's null and folds are named by the set (task_set_key), not by its position.
std::vector<std::uint64_t> stream_keys(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const std::vector<TaskSet>& sets) {
  std::vector<std::uint64_t> keys;
  for (const auto& set : sets) {
    std::vector<std::string> names{groups[set.group].model, groups[set.group].perturbation};
    for (std::size_t e : set.entries) names.push_back(dumps.entries()[e].task);
    keys.push_back(task_set_key(names));
  }
  return keys;
}

}  // namespace

std::int64_t drop_non_finite_samples(const io::DumpSet& dumps, std::vector<TaskGroup>& groups) {
  std::int64_t dropped = 0;
  for (auto& group : groups) {
    group.dropped_pos.clear();
    group.dropped_neg.clear();
    for (std::size_t e : group.entries) {
      const auto& entry = dumps.entries()[e];
      group.dropped_pos.push_back(dumps.non_finite_samples(e, io::Side::pos, group.layer_positions, group.timestep_positions));
      group.dropped_neg.push_back(dumps.non_finite_samples(e, io::Side::neg, group.layer_positions, group.timestep_positions));
      dropped += static_cast<std::int64_t>(group.dropped_pos.back().size() + group.dropped_neg.back().size());
      const UsedSamples used = used_samples(entry, group.dropped_pos.back(), group.dropped_neg.back());
      const auto& file = dumps.file_of(entry).path;
      if (used.n_pos == 0 || used.n_neg == 0 || used.pairs.empty())
        throw InputError(fmt::format("{}: {}: dropping the {} pos and {} neg samples that hold non-finite "
                                     "values leaves no {}; expected finite samples on both sides",
                                     file, entry.group_path, group.dropped_pos.back().size(),
                                     group.dropped_neg.back().size(),
                                     used.n_pos == 0 ? "pos sample" : used.n_neg == 0 ? "neg sample" : "pair"));
    }
  }
  return dropped;
}

SweepPlan plan_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const std::vector<TaskSet>& sets,
                            const MetricOptions& options) {
  check_metric_options(options);
  SweepPlan plan;
  plan.used = used_samples_of(dumps, groups);
  const auto& used = plan.used;
  if (options.chance.cv_folds > 0) require_held_out_pairs(dumps, sets, used, options.chance.cv_folds);

  plan.cells.assign(sets.size(), 0);
  plan.groups.resize(groups.size());
  const auto entries_of = [&](const std::vector<std::size_t>& unit_sets) {
    std::vector<std::size_t> needed;
    for (std::size_t set : unit_sets) needed.insert(needed.end(), sets[set].entries.begin(), sets[set].entries.end());
    std::sort(needed.begin(), needed.end());
    needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
    return needed;
  };
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto& group = groups[g];
    auto& group_plan = plan.groups[g];
    std::vector<std::size_t> group_sets;
    for (std::size_t s = 0; s < sets.size(); ++s)
      if (sets[s].group == g) {
        group_sets.push_back(s);
        plan.cells[s] = group.layer_positions.size() * group.timestep_positions.size();
      }
    if (group_sets.empty()) continue;
    std::vector<int> uses(dumps.entries().size(), 0);
    for (std::size_t set : group_sets)
      for (std::size_t e : sets[set].entries) ++uses[e];
    const bool disjoint = std::all_of(uses.begin(), uses.end(), [](int n) { return n <= 1; });
    if (disjoint)
      for (std::size_t set : group_sets) group_plan.units.push_back({{set}, entries_of({set}), {}});
    else
      group_plan.units.push_back({group_sets, entries_of(group_sets), {}});
    for (auto& unit : group_plan.units) {
      unit.layout = layout_of(dumps, unit.needed, used, uses);
      plan.buffer_floats = std::max(plan.buffer_floats, unit.layout.floats);
    }
    group_plan.dim = dumps.entries()[group_plan.units.front().needed.front()].dim;
    std::size_t index = 0;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions) {
        for (std::size_t u = 0; u < group_plan.units.size(); ++u) {
          plan.slabs.push_back({g, u, index, {l, t}});
          plan.items_per_slab.push_back(group_plan.units[u].sets.size());
        }
        ++index;
      }
  }

  plan.keys = stream_keys(dumps, groups, sets);
  return plan;
}

SweepResults execute_metric_sweep(const SweepPlan& plan, const io::DumpSet& dumps, const std::vector<TaskSet>& sets,
                                  const MetricOptions& options, int threads,
                                  const std::function<void(std::int64_t, std::int64_t)>& progress,
                                  std::pair<std::size_t, std::size_t> share) {
  threads = std::max(1, threads);
  const std::size_t first = std::min(share.first, plan.slabs.size()), count = std::min(share.second, plan.slabs.size()) - first;
  check_sweep_memory(plan, dumps, sets, options, threads);  // before any buffer is allocated
  SweepResults out;
  out.results.resize(sets.size());
  for (std::size_t s = 0; s < sets.size(); ++s) out.results[s].resize(plan.cells[s]);
  std::vector<SlabBuffer> buffers(kSlabPipelineBuffers);
  for (std::size_t b = 0; b < buffers.size() && b < count; ++b) buffers[b].reserve(plan.buffer_floats);
  std::vector<MetricWorkspace> workspaces(static_cast<std::size_t>(threads));
  const auto& used = plan.used;
  SlabPipelineSteps steps;
  steps.read = [&](std::size_t p, int buffer) {
    const std::size_t s = first + p;
    const auto& unit = plan.unit_of(plan.slabs[s]);
    read_slab(dumps, unit.needed, unit.layout, used, plan.slabs[s].where, buffers[static_cast<std::size_t>(buffer)].data());
  };
  steps.compute = [&](std::size_t p, std::size_t item, int buffer, std::size_t worker) {
    const std::size_t s = first + p;
    const auto& slab = plan.slabs[s];
    const auto& unit = plan.unit_of(slab);
    const float* base = buffers[static_cast<std::size_t>(buffer)].data();
    const std::size_t set = unit.sets[item];
    std::vector<PooledSlab> contrast;
    for (std::size_t e : sets[set].entries) contrast.push_back(pooled_slab(unit.layout, used[e], e, base));
    try {
      out.results[set][slab.index] = measure_separability(contrast, plan.groups[slab.group].dim, options, workspaces[worker], plan.keys[set]);
    } catch (const NonFiniteInput& detected) {
      report_non_finite(dumps, sets[set].entries, unit.layout, slab.where, base, detected);
    }
  };
  const auto total = static_cast<std::int64_t>(count);
  if (progress) steps.slab_done = [&](std::size_t done) { progress(static_cast<std::int64_t>(done), total); };
  const auto begin = plan.items_per_slab.begin() + static_cast<std::ptrdiff_t>(first);
  run_slab_pipeline(std::vector<std::size_t>(begin, begin + static_cast<std::ptrdiff_t>(count)), threads, steps);
  return out;
}

SweepResults run_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const std::vector<TaskSet>& sets,
                              const MetricOptions& options, const RunContext& context) {
  const auto plan = plan_metric_sweep(dumps, groups, sets, options);
  if (context.split != nullptr)
    return execute_metric_sweep_distributed(plan, dumps, sets, options, context.threads, context.progress, *context.split);
  return execute_metric_sweep(plan, dumps, sets, options, context.threads, context.progress);
}

SweepResults run_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                              const std::vector<TaskSet>& sets, const MetricOptions& options, int threads,
                              const std::function<void(std::int64_t, std::int64_t)>& progress) {
  return run_metric_sweep(dumps, groups, sets, options, RunContext{threads, progress, nullptr});
}

}  // namespace wam::analysis
