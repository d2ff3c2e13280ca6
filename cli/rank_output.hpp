#pragma once
// Whether this process writes a command's files and prints its tables: always, except on ranks
// 1.. of an MPI job, which hold the same results as rank 0 (gathered) and stop before the output.
#include "analysis/work_split.hpp"

namespace wam::cli {

inline bool this_rank_writes() {
  const auto* split = analysis::work_split();
  return split == nullptr || split->rank() == 0;
}

}  // namespace wam::cli
