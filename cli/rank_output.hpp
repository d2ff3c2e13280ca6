#pragma once
// This process' place in a distributed job, the CLI's one piece of process-wide state: main
// installs the MPI job's split (none in the plain build), and each command passes it to the library
// in the RunContext of its run. Ranks 1.. hold the same results as rank 0 (gathered) and stop
// before the output: only rank 0 writes the files and prints the tables.
#include <cstdint>
#include <functional>
#include <utility>

#include "analysis/work_split.hpp"
#include "wamsep/run_context.hpp"

namespace wam::cli {

// Null: this process is the whole job.
const analysis::WorkSplit* job_split();
void set_job_split(const analysis::WorkSplit* split);

inline bool this_rank_writes() {
  const auto* split = job_split();
  return split == nullptr || split->rank() == 0;
}

// The context of a command's run: its threads and progress, and the job's split.
inline analysis::RunContext run_context(int threads, std::function<void(std::int64_t, std::int64_t)> progress) {
  return {threads, std::move(progress), job_split()};
}

}  // namespace wam::cli
