#include "analysis/metric_sweep.hpp"

#include <algorithm>
#include <atomic>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>
#include <set>
#include <thread>

#include "analysis/pairing.hpp"
#include "io/error.hpp"

namespace wam::analysis {
namespace {

template <typename T>
std::vector<int> positions_of(const std::vector<T>& axis, const std::vector<T>& wanted, const char* option,
                              const std::string& path) {
  std::vector<int> positions;
  if (wanted.empty()) {
    for (std::size_t i = 0; i < axis.size(); ++i) positions.push_back(static_cast<int>(i));
    return positions;
  }
  for (const T& value : wanted) {
    const auto it = std::find(axis.begin(), axis.end(), value);
    if (it == axis.end())
      throw InputError(fmt::format("{}: {} is not in {} of {} (it holds {})", option, value,
                                   option[2] == 'l' ? "/layers" : "/timesteps", path, fmt::join(axis, ", ")));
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
      TaskGroup group{entry.model, entry.perturbation, {}, {}, {}};
      group.layer_positions = positions_of(file.layers, selection.layers, "--layers", file.path);
      group.timestep_positions = positions_of(file.timesteps, selection.timesteps, "--timesteps", file.path);
      groups.push_back(group);
    }
    groups[it->second].entries.push_back(i);
  }
  for (const auto& name : selection.perturbations)
    if (!perturbations_seen.count(name))
      throw InputError(fmt::format("--perturbation: '{}' is not in the dump (it holds {})", name, fmt::join(perturbations_seen, ", ")));
  for (const auto& name : selection.tasks)
    if (!tasks_seen.count(name))
      throw InputError(fmt::format("--tasks: '{}' is not in the dump (it holds {})", name, fmt::join(tasks_seen, ", ")));
  return groups;
}

namespace {

struct SlabBuffers {
  std::map<std::size_t, std::vector<float>> pos, neg;  // by entry index
};

void read_slabs(const io::DumpSet& dumps, const std::vector<std::size_t>& entries, int layer_position,
                int timestep_position, SlabBuffers& buffers) {
  for (std::size_t e : entries) {
    const auto& entry = dumps.entries()[e];
    auto& pos = buffers.pos[e];
    auto& neg = buffers.neg[e];
    pos.resize(static_cast<std::size_t>(entry.n_pos * entry.dim));
    neg.resize(static_cast<std::size_t>(entry.n_neg * entry.dim));
    dumps.read_pooled(e, io::Side::pos, layer_position, timestep_position, pos.data());
    dumps.read_pooled(e, io::Side::neg, layer_position, timestep_position, neg.data());
  }
}

}  // namespace

SweepResults run_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                              const std::vector<TaskSet>& sets, const MetricOptions& options, int threads,
                              const std::function<void(std::int64_t, std::int64_t)>& progress) {
  threads = std::max(1, threads);
  std::vector<Pairing> pairings;
  for (const auto& entry : dumps.entries()) pairings.push_back(contrast_pairs(entry));
  SweepResults out;
  out.results.resize(sets.size());
  std::int64_t total = 0, done = 0;
  for (const auto& group : groups) total += static_cast<std::int64_t>(group.layer_positions.size() * group.timestep_positions.size());
  std::vector<MetricWorkspace> workspaces(static_cast<std::size_t>(threads));

  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto& group = groups[g];
    std::vector<std::size_t> group_sets, needed;
    for (std::size_t s = 0; s < sets.size(); ++s)
      if (sets[s].group == g) {
        group_sets.push_back(s);
        needed.insert(needed.end(), sets[s].entries.begin(), sets[s].entries.end());
        out.results[s].resize(group.layer_positions.size() * group.timestep_positions.size());
      }
    std::sort(needed.begin(), needed.end());
    needed.erase(std::unique(needed.begin(), needed.end()), needed.end());
    if (group_sets.empty()) continue;
    const std::int64_t dim = dumps.entries()[needed.front()].dim;

    std::vector<std::pair<int, int>> slabs;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions) slabs.emplace_back(l, t);
    SlabBuffers current, next;
    read_slabs(dumps, needed, slabs[0].first, slabs[0].second, current);
    for (std::size_t slab = 0; slab < slabs.size(); ++slab) {
      std::atomic<std::size_t> next_set{0};
      std::vector<std::exception_ptr> worker_errors(static_cast<std::size_t>(threads));
      auto compute = [&](std::size_t worker) {
        for (std::size_t i = next_set++; i < group_sets.size(); i = next_set++) {
          const std::size_t s = group_sets[i];
          std::vector<PooledSlab> contrast;
          for (std::size_t e : sets[s].entries) {
            const auto& entry = dumps.entries()[e];
            contrast.push_back({current.pos[e].data(), entry.n_pos, current.neg[e].data(), entry.n_neg, &pairings[e].pairs});
          }
          out.results[s][slab] = measure_separability(contrast, dim, options, workspaces[worker]);
        }
      };
      auto work = [&](std::size_t worker) {
        try {
          compute(worker);
        } catch (...) {
          worker_errors[worker] = std::current_exception();
          next_set = group_sets.size();  // the others stop at their next set
        }
      };
      std::vector<std::thread> workers;
      for (int w = 0; w < threads; ++w) workers.emplace_back(work, static_cast<std::size_t>(w));
      std::exception_ptr read_error;
      try {
        if (slab + 1 < slabs.size()) read_slabs(dumps, needed, slabs[slab + 1].first, slabs[slab + 1].second, next);
      } catch (...) {
        read_error = std::current_exception();
      }
      for (auto& worker : workers) worker.join();
      for (const auto& error : worker_errors)
        if (error) std::rethrow_exception(error);
      if (read_error) std::rethrow_exception(read_error);
      std::swap(current, next);
      if (progress) progress(++done, total);
    }
  }
  return out;
}

}  // namespace wam::analysis
