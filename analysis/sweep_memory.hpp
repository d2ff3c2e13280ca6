#pragma once
// What a metric sweep holds in memory at its peak, from its plan alone (before any read): the slab
// pipeline's buffers (kSlabPipelineBuffers slabs of the largest unit), and per worker thread the
// workspaces of one row (its contrastive rows and the PCA's, at the worst route top_directions
// can take for that size). Grows linearly with N x D of one slab, never with the whole dump.
#include <cstdint>
#include <string>
#include <vector>

#include "analysis/metric_sweep_plan.hpp"

namespace wam::analysis {

struct SweepMemory {
  std::uint64_t bytes = 0;             // the total
  std::uint64_t buffer_bytes = 0;      // one slab buffer (there are kSlabPipelineBuffers)
  std::uint64_t workspace_bytes = 0;   // one thread's workspaces (there are `threads`)
  std::string largest_slab;            // names the unit with the largest buffer or workspace
};

SweepMemory sweep_memory(const SweepPlan& plan, const io::DumpSet& dumps, const std::vector<TaskSet>& sets,
                         const MetricOptions& options, int threads);

// Throws ParameterError (metric_memory_bytes) where options.memory_bytes > 0 and the sweep needs
// more: which slab, how much, and the --memory that would do.
void check_sweep_memory(const SweepPlan& plan, const io::DumpSet& dumps, const std::vector<TaskSet>& sets,
                        const MetricOptions& options, int threads);

}  // namespace wam::analysis
