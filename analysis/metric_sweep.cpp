#include "analysis/metric_sweep.hpp"

#include <algorithm>
#include <atomic>
#include <barrier>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>
#include <set>
#include <stdexcept>
#include <thread>

#include "analysis/pairing.hpp"
#include "analysis/slab_buffer.hpp"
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

// Where each needed entry's pos and neg rows of one (layer, timestep) sit in a slab buffer.
struct SlabLayout {
  std::vector<std::size_t> pos_offset, neg_offset;  // by entry index
  std::size_t floats = 0;
};

SlabLayout layout_of(const io::DumpSet& dumps, const std::vector<std::size_t>& entries) {
  SlabLayout layout;
  layout.pos_offset.assign(dumps.entries().size(), 0);
  layout.neg_offset.assign(dumps.entries().size(), 0);
  for (std::size_t e : entries) {
    const auto& entry = dumps.entries()[e];
    layout.pos_offset[e] = layout.floats;
    layout.floats += static_cast<std::size_t>(entry.n_pos * entry.dim);
    layout.neg_offset[e] = layout.floats;
    layout.floats += static_cast<std::size_t>(entry.n_neg * entry.dim);
  }
  return layout;
}

// Non-finite values are not scanned for here: measure_separability detects them from the
// projections, and report_non_finite then names the value as the reader would have.
void read_slab(const io::DumpSet& dumps, const std::vector<std::size_t>& entries, const SlabLayout& layout,
               std::pair<int, int> slab, float* base) {
  for (std::size_t e : entries) {
    dumps.read_pooled(e, io::Side::pos, slab.first, slab.second, base + layout.pos_offset[e],
                      io::DumpSet::FiniteCheck::deferred);
    dumps.read_pooled(e, io::Side::neg, slab.first, slab.second, base + layout.neg_offset[e],
                      io::DumpSet::FiniteCheck::deferred);
  }
}

[[noreturn]] void report_non_finite(const io::DumpSet& dumps, const std::vector<std::size_t>& entries,
                                    const SlabLayout& layout, std::pair<int, int> slab, const float* base,
                                    const NonFiniteInput& detected) {
  for (std::size_t e : entries) {
    dumps.require_finite_pooled(e, io::Side::pos, slab.first, slab.second, base + layout.pos_offset[e]);
    dumps.require_finite_pooled(e, io::Side::neg, slab.first, slab.second, base + layout.neg_offset[e]);
  }
  throw std::logic_error(fmt::format("separability: {} although every input value is finite", detected.what()));
}

// helpers threads that live for the whole sweep: per-thread scratch (pca's buffers, the metric
// workspaces) is allocated and first-touched once, not once per slab.
class PersistentWorkers {
 public:
  explicit PersistentWorkers(int helpers) : sync_(helpers + 1) {
    for (int w = 0; w < helpers; ++w) threads_.emplace_back([this, w] { loop(static_cast<std::size_t>(w)); });
  }
  ~PersistentWorkers() {
    stop_ = true;
    sync_.arrive_and_wait();
    for (auto& thread : threads_) thread.join();
  }
  // Runs job(w) on every helper w while this thread runs own(); returns when all have finished.
  // Neither may throw.
  void run(const std::function<void(std::size_t)>& job, const std::function<void()>& own) {
    job_ = &job;
    sync_.arrive_and_wait();
    own();
    sync_.arrive_and_wait();
  }

 private:
  void loop(std::size_t worker) {
    for (;;) {
      sync_.arrive_and_wait();
      if (stop_) return;
      (*job_)(worker);
      sync_.arrive_and_wait();
    }
  }
  std::barrier<> sync_;  // its phases order the plain reads and writes of job_ and stop_
  std::vector<std::thread> threads_;
  const std::function<void(std::size_t)>* job_ = nullptr;
  bool stop_ = false;
};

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
  PersistentWorkers helpers(threads - 1);
  SlabBuffer current, next;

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
    const SlabLayout layout = layout_of(dumps, needed);

    std::vector<std::pair<int, int>> slabs;
    for (int l : group.layer_positions)
      for (int t : group.timestep_positions) slabs.emplace_back(l, t);
    read_slab(dumps, needed, layout, slabs[0], current.reserve(layout.floats));
    next.reserve(layout.floats);
    for (std::size_t slab = 0; slab < slabs.size(); ++slab) {
      const float* base = current.data();
      std::atomic<std::size_t> next_set{0};
      // The first failing set in set order wins, whatever the thread timing: every set before it
      // was claimed before it and runs to the end.
      std::vector<std::pair<std::size_t, std::exception_ptr>> errors(static_cast<std::size_t>(threads));
      const std::function<void(std::size_t)> compute = [&](std::size_t worker) {
        std::size_t i = 0;
        try {
          for (i = next_set++; i < group_sets.size(); i = next_set++) {
            const std::size_t s = group_sets[i];
            std::vector<PooledSlab> contrast;
            for (std::size_t e : sets[s].entries) {
              const auto& entry = dumps.entries()[e];
              contrast.push_back({base + layout.pos_offset[e], entry.n_pos, base + layout.neg_offset[e], entry.n_neg,
                                  &pairings[e].pairs});
            }
            try {
              out.results[s][slab] = measure_separability(contrast, dim, options, workspaces[worker]);
            } catch (const NonFiniteInput& detected) {
              report_non_finite(dumps, sets[s].entries, layout, slabs[slab], base, detected);
            }
          }
        } catch (...) {
          errors[worker] = {i, std::current_exception()};
          next_set = group_sets.size();  // the others stop at their next set
        }
      };
      std::exception_ptr read_error;
      helpers.run(compute, [&] {
        try {
          if (slab + 1 < slabs.size()) read_slab(dumps, needed, layout, slabs[slab + 1], next.data());
        } catch (...) {
          read_error = std::current_exception();
        }
        compute(static_cast<std::size_t>(threads - 1));
      });
      const auto first_error = std::min_element(errors.begin(), errors.end(), [](const auto& a, const auto& b) {
        return a.second && (!b.second || a.first < b.first);
      });
      if (first_error->second) std::rethrow_exception(first_error->second);
      if (read_error) std::rethrow_exception(read_error);
      std::swap(current, next);
      if (progress) progress(++done, total);
    }
  }
  return out;
}

}  // namespace wam::analysis
