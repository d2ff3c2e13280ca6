#pragma once
// The bases of a run on the ranks of a distributed job (analysis/work_split.hpp, README "MPI").
//
// A basis' rows are cut into chunks of at most kBasisChunkRows rows (whole pairs, in the order of
// the job's slabs), fixed by the data alone. A basis of one chunk is computed whole by one rank
// (the jobs of one chunk are shared out like slabs) exactly as one process computes it. A basis of
// several chunks is computed by all ranks together: in every pass of the randomized SVD rank r
// computes W_c = A_c'A_c Q for its chunks (share_of), sums them up a fixed binary tree over the
// chunk indices (node [a, b) = [a, m) + [m, b), m = (a + b) / 2), sends the nodes it holds whole,
// and every rank completes the same tree from them. The additions and their order depend on the
// chunks only, so the result is bitwise the same for any number of ranks; against one process
// (the plain build, which sums every block into one accumulator) only the order of the double
// additions differs.
#include <cstdint>
#include <functional>
#include <vector>

#include "wamsep/subspace_basis.hpp"

namespace wam::analysis {

class WorkSplit;

inline constexpr std::int64_t kBasisChunkRows = 16384;

// The chunks of a job's rows: each a list of slabs with their pair ranges.
std::vector<std::vector<ContrastSlab>> basis_chunks(const io::DumpSet& dumps, const BasisJob& job);

// Every job's basis on every rank. progress(done, total): rows streamed by this rank, all passes.
std::vector<SubspaceBasis> compute_subspace_bases_distributed(const io::DumpSet& dumps, const std::vector<BasisJob>& jobs,
                                                              const BasisOptions& options, const WorkSplit& split,
                                                              const std::function<void(std::int64_t, std::int64_t)>& progress = {});

}  // namespace wam::analysis
