#pragma once
// How one run is carried out, passed explicitly to run_metric_sweep, run_pairwise and
// run_basis_sweep: the threads, a progress callback and the work split of a distributed job. The
// results do not depend on any of them.
#include <cstdint>
#include <functional>

namespace wam::analysis {

class WorkSplit;  // the ranks of a distributed job (an MPI job of the CLI); the library never sees MPI

struct RunContext {
  int threads = 1;
  // (done, total) in the run's units (cells of a sweep, rows streamed by a basis sweep); may be empty.
  std::function<void(std::int64_t, std::int64_t)> progress;
  // Null: this process is the whole job. Otherwise every rank computes its share and gets every
  // result (the same on every rank, for any number of ranks).
  const WorkSplit* split = nullptr;
};

}  // namespace wam::analysis
