#include "parallel/mpi_job.hpp"

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fcntl.h>
#include <limits>
#define OMPI_SKIP_MPICXX 1  // the C API only: no libmpi_cxx
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <stdexcept>
#include <thread>
#include <unistd.h>

namespace wam::parallel {
namespace {

// Test only (README "MPI", "Faults"): WAM_TEST_RANK_FAULT=R:throw makes rank R throw, and R:kill
// makes it kill itself with SIGKILL, where it would first send its results.
void injected_fault(int rank, bool& own_failure) {
  const char* text = std::getenv("WAM_TEST_RANK_FAULT");
  if (!text) return;
  const std::string value(text);
  const auto colon = value.find(':');
  if (colon == std::string::npos || std::atoi(value.substr(0, colon).c_str()) != rank) return;
  const std::string kind = value.substr(colon + 1);
  if (kind == "kill") std::raise(SIGKILL);
  if (kind == "throw") {
    own_failure = true;
    throw std::runtime_error("WAM_TEST_RANK_FAULT: this rank threw before sending its results, as the test asked");
  }
}

void write_line(int fd, std::string line) {
  line += '\n';
  for (std::size_t at = 0; at < line.size();) {
    const ssize_t n = ::write(fd, line.data() + at, line.size() - at);
    if (n <= 0) return;
    at += static_cast<std::size_t>(n);
  }
}

}  // namespace

MpiJob::MpiJob(int* argc, char*** argv) {
  int provided = 0;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);  // MPI is called from the main thread only
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
  if (rank_ > 0) {
    stderr_fd_ = ::dup(STDERR_FILENO);
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      ::dup2(null, STDOUT_FILENO);
      ::dup2(null, STDERR_FILENO);
      ::close(null);
    }
  }
}

MpiJob::~MpiJob() {
  if (const char* stats = std::getenv("WAM_MPI_STATS"); stats && std::string(stats) == "1")
    write_line(stderr_fd_, "mpi: rank " + std::to_string(rank_) + " of " + std::to_string(ranks_) + " sent " +
                               std::to_string(sent_bytes_) + " bytes in " + std::to_string(gathers_) + " gathers");
  MPI_Finalize();
}

std::vector<std::string> MpiJob::all_gather(const std::string& mine) const {
  if (!fault_checked_) {
    fault_checked_ = true;
    injected_fault(rank_, own_failure_);
  }
  sent_bytes_ += mine.size();
  ++gathers_;
  // Sizes first (64-bit), then the bytes in pieces of at most INT_MAX (MPI's counts are int).
  const auto size = static_cast<unsigned long long>(mine.size());
  std::vector<unsigned long long> sizes(static_cast<std::size_t>(ranks_));
  MPI_Allgather(&size, 1, MPI_UNSIGNED_LONG_LONG, sizes.data(), 1, MPI_UNSIGNED_LONG_LONG, MPI_COMM_WORLD);
  std::vector<std::string> all(static_cast<std::size_t>(ranks_));
  for (int r = 0; r < ranks_; ++r) all[static_cast<std::size_t>(r)].resize(sizes[static_cast<std::size_t>(r)]);
  constexpr unsigned long long kPiece = std::numeric_limits<int>::max() / 2;
  for (unsigned long long offset = 0;; offset += kPiece) {
    bool more = false;
    std::vector<int> counts(static_cast<std::size_t>(ranks_)), displacements(static_cast<std::size_t>(ranks_));
    std::string piece_buffer;
    std::size_t total = 0;
    for (int r = 0; r < ranks_; ++r) {
      const auto s = sizes[static_cast<std::size_t>(r)];
      const auto n = s > offset ? std::min(kPiece, s - offset) : 0ull;
      more = more || s > offset + kPiece;
      counts[static_cast<std::size_t>(r)] = static_cast<int>(n);
      displacements[static_cast<std::size_t>(r)] = static_cast<int>(total);
      total += n;
    }
    if (total > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw std::runtime_error("all_gather: a piece exceeds MPI's int count");
    piece_buffer.resize(total);
    const int my_count = counts[static_cast<std::size_t>(rank_)];
    MPI_Allgatherv(my_count > 0 ? mine.data() + offset : nullptr, my_count, MPI_CHAR, piece_buffer.data(), counts.data(),
                   displacements.data(), MPI_CHAR, MPI_COMM_WORLD);
    for (int r = 0; r < ranks_; ++r)
      all[static_cast<std::size_t>(r)].replace(offset, static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]),
                                               piece_buffer, static_cast<std::size_t>(displacements[static_cast<std::size_t>(r)]),
                                               static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]));
    if (!more) break;
  }
  return all;
}

void MpiJob::fail(int code, const std::string& line) const {
  std::string text = line;
  if (own_failure_ && ranks_ > 1) {
    const std::string program = "wam-separability: ";
    text.insert(text.starts_with(program) ? program.size() : 0, "rank " + std::to_string(rank_) + " of " + std::to_string(ranks_) + ": ");
  }
  if (rank_ > 0 && !own_failure_) std::this_thread::sleep_for(std::chrono::seconds(10));  // rank 0 aborts the job first
  write_line(stderr_fd_, text);
  MPI_Abort(MPI_COMM_WORLD, code == 0 ? 1 : code);
  std::_Exit(code == 0 ? 1 : code);
}

}  // namespace wam::parallel
