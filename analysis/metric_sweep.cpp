#include "wamsep/metric_sweep.hpp"

#include <algorithm>
#include <cstring>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>
#include <set>
#include <stdexcept>

#include "analysis/pairing.hpp"
#include "analysis/random_stream.hpp"
#include "analysis/slab_buffer.hpp"
#include "analysis/slab_pipeline.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {
namespace {

// The positions along `axis` (the file's /layers or /timesteps, named `dataset`) of the `wanted`
// values; all of them when `wanted` is empty.
template <typename T>
std::vector<int> positions_of(const std::vector<T>& axis, const std::vector<T>& wanted, Parameter parameter,
                              const char* dataset, const std::string& path) {
  std::vector<int> positions;
  if (wanted.empty()) {
    for (std::size_t i = 0; i < axis.size(); ++i) positions.push_back(static_cast<int>(i));
    return positions;
  }
  for (const T& value : wanted) {
    const auto it = std::find(axis.begin(), axis.end(), value);
    if (it == axis.end())
      throw ParameterError(parameter, fmt::format("{} is not in {} of {} (it holds {})", value, dataset, path, fmt::join(axis, ", ")));
    positions.push_back(static_cast<int>(it - axis.begin()));
  }
  return positions;
}

}  // namespace

std::vector<TaskGroup> select_task_groups(const io::DumpSet& dumps, const SweepSelection& selection) {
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
      group.layer_positions = positions_of(file.layers, selection.layers, Parameter::selection_layers, "/layers", file.path);
      group.timestep_positions = positions_of(file.timesteps, selection.timesteps, Parameter::selection_timesteps,
                                              "/timesteps", file.path);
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

namespace {

// New index of every sample once the dropped ones are removed (-1 for a dropped one).
std::vector<std::int64_t> renumbering(std::int64_t n, const std::vector<std::int64_t>& dropped) {
  std::vector<std::int64_t> index(static_cast<std::size_t>(n), 0);
  for (std::int64_t d : dropped) index[static_cast<std::size_t>(d)] = -1;
  std::int64_t next = 0;
  for (auto& i : index) i = i < 0 ? -1 : next++;
  return index;
}

// The samples of one entry that the rows use, and the pairs between them in that numbering.
struct UsedSamples {
  std::int64_t n_pos = 0, n_neg = 0;
  const std::vector<std::int64_t>* dropped_pos = nullptr;
  const std::vector<std::int64_t>* dropped_neg = nullptr;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
};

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

// Where each needed entry's pos and neg rows of one (layer, timestep) sit in a slab buffer, and,
// for an entry that several sets pool (pairwise), its contrastive rows, computed once per slab
// right after the read. An entry used by one set only (separability) gets none: its set computes
// them itself, in parallel with the others, instead of lengthening the one-at-a-time read.
struct SlabLayout {
  std::vector<std::size_t> pos_offset, neg_offset, differences_offset;  // by entry index
  std::vector<char> shared;                                              // by entry index
  std::size_t floats = 0;
};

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

SweepResults run_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                              const std::vector<TaskSet>& sets, const MetricOptions& options, int threads,
                              const std::function<void(std::int64_t, std::int64_t)>& progress) {
  check_metric_options(options);
  threads = std::max(1, threads);
  static const std::vector<std::int64_t> none;
  std::vector<UsedSamples> used(dumps.entries().size());
  for (const auto& group : groups)
    for (std::size_t i = 0; i < group.entries.size(); ++i) {
      const std::size_t e = group.entries[i];
      used[e] = used_samples(dumps.entries()[e], i < group.dropped_pos.size() ? group.dropped_pos[i] : none,
                             i < group.dropped_neg.size() ? group.dropped_neg[i] : none);
    }

  // A held-out loss needs two pairs in every set (after drop_non_finite_samples): say so before any read.
  if (options.chance.cv_folds > 0)
    for (const auto& set : sets) {
      std::size_t pairs = 0;
      for (std::size_t e : set.entries) pairs += used[e].pairs.size();
      if (pairs < 2) {
        const auto& entry = dumps.entries()[set.entries.front()];
        throw InputError(fmt::format("{}: {}: {} pair{} to use; the held-out loss ({} = {}) needs at least 2",
                                     dumps.file_of(entry).path, entry.group_path, pairs, pairs == 1 ? "" : "s",
                                     parameter_name(Parameter::metric_cv_folds), options.chance.cv_folds));
      }
    }

  // What one pipeline slab holds: some of a group's sets, the entries they read at one (layer,
  // timestep) and where those sit in a slab buffer. Where every entry serves one set only
  // (separability) each set is a slab of its own: buffers of one task instead of all tasks keep
  // the sweep's fresh memory small (first-touching a page costs ~11 us on the target machines).
  struct UnitPlan {
    std::vector<std::size_t> sets, needed;
    SlabLayout layout;
  };
  struct GroupPlan {
    std::vector<UnitPlan> units;
    std::int64_t dim = 0;
  };
  SweepResults out;
  out.results.resize(sets.size());
  std::vector<GroupPlan> plans(groups.size());
  struct Slab {
    std::size_t group, unit, index;  // index: position in the group's (layer, timestep) grid
    std::pair<int, int> where;
  };
  std::vector<Slab> slabs;
  std::vector<std::size_t> items_per_slab;
  std::size_t buffer_floats = 0;
  const auto entries_of = [&](const std::vector<std::size_t>& unit_sets) {
    std::vector<std::size_t> needed;
    for (std::size_t set : unit_sets) needed.insert(needed.end(), sets[set].entries.begin(), sets[set].entries.end());
    std::sort(needed.begin(), needed.end());
    needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
    return needed;
  };
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto& group = groups[g];
    auto& plan = plans[g];
    std::vector<std::size_t> group_sets;
    for (std::size_t s = 0; s < sets.size(); ++s)
      if (sets[s].group == g) {
        group_sets.push_back(s);
        out.results[s].resize(group.layer_positions.size() * group.timestep_positions.size());
      }
    if (group_sets.empty()) continue;
    std::vector<int> uses(dumps.entries().size(), 0);
    for (std::size_t set : group_sets)
      for (std::size_t e : sets[set].entries) ++uses[e];
    const bool disjoint = std::all_of(uses.begin(), uses.end(), [](int n) { return n <= 1; });
    if (disjoint)
      for (std::size_t set : group_sets) plan.units.push_back({{set}, entries_of({set}), {}});
    else
      plan.units.push_back({group_sets, entries_of(group_sets), {}});
    for (auto& unit : plan.units) {
      unit.layout = layout_of(dumps, unit.needed, used, uses);
      buffer_floats = std::max(buffer_floats, unit.layout.floats);
    }
    plan.dim = dumps.entries()[plan.units.front().needed.front()].dim;
    std::size_t index = 0;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions) {
        for (std::size_t u = 0; u < plan.units.size(); ++u) {
          slabs.push_back({g, u, index, {l, t}});
          items_per_slab.push_back(plan.units[u].sets.size());
        }
        ++index;
      }
  }

  std::vector<SlabBuffer> buffers(kSlabPipelineBuffers);
  for (std::size_t b = 0; b < buffers.size() && b < slabs.size(); ++b) buffers[b].reserve(buffer_floats);
  std::vector<MetricWorkspace> workspaces(static_cast<std::size_t>(threads));
  // The random streams of a set's null and folds are named by the set, not by its position.
  std::vector<std::uint64_t> keys;
  for (const auto& set : sets) {
    std::string name = groups[set.group].model + '\n' + groups[set.group].perturbation;
    for (std::size_t e : set.entries) name += '\n' + dumps.entries()[e].task;
    keys.push_back(stream_key(name));
  }
  SlabPipelineSteps steps;
  const auto unit_of = [&](std::size_t s) -> const UnitPlan& { return plans[slabs[s].group].units[slabs[s].unit]; };
  steps.read = [&](std::size_t s, int buffer) {
    const auto& unit = unit_of(s);
    read_slab(dumps, unit.needed, unit.layout, used, slabs[s].where, buffers[static_cast<std::size_t>(buffer)].data());
  };
  steps.compute = [&](std::size_t s, std::size_t item, int buffer, std::size_t worker) {
    const auto& unit = unit_of(s);
    const float* base = buffers[static_cast<std::size_t>(buffer)].data();
    const std::size_t set = unit.sets[item];
    std::vector<PooledSlab> contrast;
    for (std::size_t e : sets[set].entries) contrast.push_back(pooled_slab(unit.layout, used[e], e, base));
    try {
      out.results[set][slabs[s].index] =
          measure_separability(contrast, plans[slabs[s].group].dim, options, workspaces[worker], keys[set]);
    } catch (const NonFiniteInput& detected) {
      report_non_finite(dumps, sets[set].entries, unit.layout, slabs[s].where, base, detected);
    }
  };
  const auto total = static_cast<std::int64_t>(slabs.size());
  if (progress) steps.slab_done = [&](std::size_t done) { progress(static_cast<std::int64_t>(done), total); };
  run_slab_pipeline(items_per_slab, threads, steps);
  return out;
}

}  // namespace wam::analysis
