#pragma once
// The MPI job this process is a rank of (built with -DWAM_MPI=ON; README "MPI"): the work split
// the analysis layer shares its slabs and row chunks by, and how a rank's failure ends the job.
//
// Rank 0 alone speaks: the other ranks' stdout and stderr go to /dev/null from MPI_Init on (their
// progress lines, warnings and tables repeat rank 0's), and only a failure of their own is written,
// as one line naming the rank, to the stderr they started with.
#include <string>
#include <vector>

#include "analysis/work_split.hpp"

namespace wam::parallel {

class MpiJob final : public analysis::WorkSplit {
 public:
  MpiJob(int* argc, char*** argv);  // MPI_Init
  ~MpiJob() override;                // MPI_Finalize
  MpiJob(const MpiJob&) = delete;
  MpiJob& operator=(const MpiJob&) = delete;

  int rank() const override { return rank_; }
  int ranks() const override { return ranks_; }
  std::vector<std::string> all_gather(const std::string& mine) const override;
  void own_share_failed() const override { own_failure_ = true; }

  // Ends the whole job with exit code `code` after `line` ("wam-separability: error: ..."). A
  // failure of this rank's own share is written at once with "rank r of R" after the program's
  // name, then MPI_Abort; any other failure is the same on every rank (a bad option, a file every
  // rank opened), so rank 0 writes it as the plain build does and the others stay silent, waiting
  // for rank 0's abort (and speaking for themselves only if it never comes).
  [[noreturn]] void fail(int code, const std::string& line) const;

 private:
  int rank_ = 0, ranks_ = 1;
  int stderr_fd_ = 2;  // the stderr this rank started with
  mutable bool own_failure_ = false;
  mutable unsigned long long sent_bytes_ = 0, gathers_ = 0;  // WAM_MPI_STATS=1: one line per rank at the end
  mutable bool fault_checked_ = false;
};

}  // namespace wam::parallel
