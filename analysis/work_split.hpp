#pragma once
// How the work of one run is split between the processes of a distributed job (the ranks of an MPI
// job, README "MPI"). The analysis layer knows only this interface, given to each run in its
// RunContext (wamsep/run_context.hpp): the plain build passes none (one process does everything)
// and never sees MPI; the MPI build's cli passes parallel/'s.
//
// What a rank computes is fixed by the work's own indices (slab s, row chunk c), never by timing,
// and the results are put together in that index order on every rank: the outputs do not depend on
// the number of ranks.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace wam::analysis {

class WorkSplit {
 public:
  virtual ~WorkSplit() = default;
  virtual int rank() const = 0;
  virtual int ranks() const = 0;
  // Collective: every rank passes its bytes and gets every rank's, in rank order.
  virtual std::vector<std::string> all_gather(const std::string& mine) const = 0;
  // Called by a rank whose own share of the work threw, before the exception goes on: that error is
  // this rank's alone, so it is reported at once, naming the rank, and ends the job.
  virtual void own_share_failed() const {}
};

// Items [first, last) of `count` for `rank` of `ranks`: contiguous, in index order, sizes differing
// by at most one (the last ranks get the larger ones), so the last items belong to the last rank.
std::pair<std::size_t, std::size_t> share_of(std::size_t count, int rank, int ranks);

}  // namespace wam::analysis
