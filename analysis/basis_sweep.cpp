// run_basis_sweep (wamsep/subspace_basis.hpp): the bases of a run, in this process or on the ranks
// of a distributed job, with the progress in rows streamed.
#include <algorithm>

#include "analysis/distributed_basis.hpp"
#include "analysis/pairing.hpp"
#include "wamsep/subspace_basis.hpp"

namespace wam::analysis {
namespace {

// The contrast rows of a job: its pairs times the rows per sample (1 for pooled sets).
std::int64_t job_rows(const io::DumpSet& dumps, const BasisJob& job) {
  std::int64_t rows = 0;
  for (const auto& slab : job.slabs()) {
    const auto& entry = dumps.entries()[slab.entry];
    rows += static_cast<std::int64_t>(contrast_pairs(entry).pairs.size()) * std::max<std::int64_t>(1, entry.rows_per_sample);
  }
  return rows;
}

}  // namespace

std::vector<SubspaceBasis> run_basis_sweep(const io::DumpSet& dumps, const std::vector<BasisJob>& jobs, const BasisOptions& options,
                                           const RunContext& context) {
  const auto report = [&](std::int64_t done, std::int64_t total) {
    if (context.progress) context.progress(done, total);
  };
  if (context.split != nullptr) return compute_subspace_bases_distributed(dumps, jobs, options, *context.split, report);
  // Progress in rows streamed; until a basis' passes are known, 4 are assumed (and the count held below the total).
  std::int64_t total_rows = 0, streamed = 0, passes = 4, rows_before = 0;
  for (const auto& job : jobs) total_rows += job_rows(dumps, job);
  std::vector<SubspaceBasis> bases;
  for (const auto& job : jobs) {
    bases.push_back(compute_subspace_basis(dumps, job, options, [&](Eigen::Index rows) {
      streamed += rows;
      report(std::min(streamed, total_rows * passes - 1), total_rows * passes);
    }));
    passes = std::max(1, bases.back().passes);
    rows_before += bases.back().n_rows;
    streamed = rows_before * passes;
  }
  report(total_rows * passes, total_rows * passes);
  return bases;
}

}  // namespace wam::analysis
