#include "analysis/sweep_memory.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "analysis/slab_pipeline.hpp"
#include "io/read_limits.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {
namespace {

constexpr double kMiB = 1024.0 * 1024.0;

// One row's workspaces: its contrastive rows (unless shared in the slab) and the PCA's largest
// route: Krylov's basis, then the explicit route it may fall back to (pca/top_directions.cpp).
std::uint64_t row_workspace_bytes(std::uint64_t pairs, std::uint64_t points, std::uint64_t dim, bool own_differences,
                                  const MetricOptions& options) {
  std::uint64_t bytes = own_differences ? pairs * dim * 4 : 0;
  const std::uint64_t krylov = 112 * dim * 8;
  const std::uint64_t explicit_route = pairs <= dim ? (pairs * dim + pairs * pairs) * 8 : (128 * dim + dim * dim) * 8;
  bytes += std::max(krylov, explicit_route);
  bytes += points * (static_cast<std::uint64_t>(options.pca.k) + 4) * 8;  // projections, the SVM's arrays
  // A centred chance level redoes the PCA from the Gram matrix of the points (analysis/chance_level.cpp).
  if (options.chance.permutations > 0 && options.pca.center) bytes += points * points * 8;
  return bytes;
}

}  // namespace

SweepMemory sweep_memory(const SweepPlan& plan, const io::DumpSet& dumps, const std::vector<TaskSet>& sets,
                         const MetricOptions& options, int threads) {
  SweepMemory memory;
  std::uint64_t largest = 0;
  for (const auto& group : plan.groups)
    for (const auto& unit : group.units) {
      const std::uint64_t buffer = static_cast<std::uint64_t>(unit.layout.floats) * 4;
      std::uint64_t workspace = 0;
      for (std::size_t s : unit.sets) {
        std::uint64_t pairs = 0, points = 0;
        bool own = false;
        for (std::size_t e : sets[s].entries) {
          pairs += plan.used[e].pairs.size();
          points += static_cast<std::uint64_t>(plan.used[e].n_pos + plan.used[e].n_neg);
          own = own || !unit.layout.shared[e];
        }
        workspace = std::max(workspace, row_workspace_bytes(pairs, points, static_cast<std::uint64_t>(group.dim), own, options));
      }
      // float16 datasets are read through a block of halves per reading thread (io/read_limits.hpp);
      // the pipeline's reads may come from any of its threads.
      std::uint64_t float16 = 0;
      for (std::size_t e : unit.needed) {
        const auto& entry = dumps.entries()[e];
        if (entry.pos.dtype != "float16" && entry.neg.dtype != "float16") continue;
        const auto halves = static_cast<std::uint64_t>(std::max(entry.n_pos, entry.n_neg) * entry.dim);
        float16 = std::max(float16, std::min<std::uint64_t>(halves, io::kFloat16BlockValues) * 2);
      }
      const std::uint64_t total = kSlabPipelineBuffers * buffer + static_cast<std::uint64_t>(threads) * (workspace + float16);
      memory.buffer_bytes = std::max(memory.buffer_bytes, buffer);
      memory.workspace_bytes = std::max(memory.workspace_bytes, workspace);
      if (total >= largest) {
        largest = total;
        std::string tasks;
        for (std::size_t e : unit.needed) tasks += (tasks.empty() ? "" : "+") + dumps.entries()[e].task;
        const auto& entry = dumps.entries()[unit.needed.front()];
        memory.largest_slab = fmt::format("{}: {} (D = {}, {} sample{} a side at most)", dumps.file_of(entry).path,
                                          entry.group_path.substr(0, entry.group_path.rfind('/')) + "/" + tasks, group.dim,
                                          std::max(entry.n_pos, entry.n_neg), std::max(entry.n_pos, entry.n_neg) == 1 ? "" : "s");
      }
    }
  memory.bytes = largest;
  return memory;
}

void check_sweep_memory(const SweepPlan& plan, const io::DumpSet& dumps, const std::vector<TaskSet>& sets,
                        const MetricOptions& options, int threads) {
  if (options.memory_bytes == 0) return;
  const SweepMemory need = sweep_memory(plan, dumps, sets, options, threads);
  if (need.bytes <= options.memory_bytes) return;
  throw ParameterError(
      Parameter::metric_memory_bytes,
      fmt::format("{:.1f} MiB is too little for the slabs of {} (every layer and timestep): they need {:.1f} MiB "
                  "({} read buffers of {:.1f} MiB and {} thread{}' workspaces of {:.1f} MiB); give at least {}M, or fewer threads",
                  options.memory_bytes / kMiB, need.largest_slab, need.bytes / kMiB, kSlabPipelineBuffers,
                  need.buffer_bytes / kMiB, threads, threads == 1 ? "" : "s", need.workspace_bytes / kMiB,
                  static_cast<std::uint64_t>(need.bytes / kMiB) + 1));
}

}  // namespace wam::analysis
