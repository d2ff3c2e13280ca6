#include "analysis/metric_sweep.hpp"

#include <algorithm>
#include <atomic>
#include <barrier>
#include <cstring>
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
               const std::vector<UsedSamples>& used, std::pair<int, int> slab, float* base) {
  for (std::size_t e : entries) {
    const auto& entry = dumps.entries()[e];
    dumps.read_pooled(e, io::Side::pos, slab.first, slab.second, base + layout.pos_offset[e],
                      io::DumpSet::FiniteCheck::deferred);
    dumps.read_pooled(e, io::Side::neg, slab.first, slab.second, base + layout.neg_offset[e],
                      io::DumpSet::FiniteCheck::deferred);
    compact_rows(base + layout.pos_offset[e], entry.n_pos, entry.dim, *used[e].dropped_pos);
    compact_rows(base + layout.neg_offset[e], entry.n_neg, entry.dim, *used[e].dropped_neg);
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
        throw InputError(fmt::format("--drop-nonfinite: {}: {}: dropping the {} pos and {} neg samples that hold non-finite "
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
  threads = std::max(1, threads);
  static const std::vector<std::int64_t> none;
  std::vector<UsedSamples> used(dumps.entries().size());
  for (const auto& group : groups)
    for (std::size_t i = 0; i < group.entries.size(); ++i) {
      const std::size_t e = group.entries[i];
      used[e] = used_samples(dumps.entries()[e], i < group.dropped_pos.size() ? group.dropped_pos[i] : none,
                             i < group.dropped_neg.size() ? group.dropped_neg[i] : none);
    }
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
    read_slab(dumps, needed, layout, used, slabs[0], current.reserve(layout.floats));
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
            for (std::size_t e : sets[s].entries)
              contrast.push_back({base + layout.pos_offset[e], used[e].n_pos, base + layout.neg_offset[e], used[e].n_neg,
                                  &used[e].pairs});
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
          if (slab + 1 < slabs.size()) read_slab(dumps, needed, layout, used, slabs[slab + 1], next.data());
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
