// Issue 12, item 12: on shared nodes other processes hold the cores. --threads 2 must then be no
// slower than 1.5 x --threads 1: a descheduled thread must never stall the others each block.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "cli_runner.hpp"

namespace fs = std::filesystem;

namespace {

// Two processes spinning on the cores for the lifetime of this object.
class BusyLoops {
 public:
  BusyLoops() {
    for (int i = 0; i < 2; ++i) {
      const pid_t pid = ::fork();
      if (pid == 0) {
        volatile unsigned long spins = 0;
        for (;;) spins = spins + 1;
      }
      pids_.push_back(pid);
    }
  }
  ~BusyLoops() {
    for (const pid_t pid : pids_)
      if (pid > 0) ::kill(pid, SIGKILL);
    for (const pid_t pid : pids_)
      if (pid > 0) ::waitpid(pid, nullptr, 0);
  }

 private:
  std::vector<pid_t> pids_;
};

double seconds_of(const std::string& args) {
  const auto start = std::chrono::steady_clock::now();
  const auto result = run_cli(args);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  INFO(args << "\n" << result.err);
  REQUIRE(result.exit_code == 0);
  return seconds;
}

// Best of `repeats` runs of each, interleaved, so that a burst of load elsewhere on a shared
// machine does not fall on one thread count only.
void check_two_threads_not_slower(const std::string& command, int repeats) {
  double best[2] = {1e300, 1e300};
  for (int r = 0; r < repeats; ++r)
    for (const int threads : {1, 2}) best[threads - 1] = std::min(best[threads - 1], seconds_of(command + " --threads " + std::to_string(threads)));
  INFO(command << ": best wall --threads 1: " << best[0] << " s, --threads 2: " << best[1] << " s");
  CHECK(best[1] <= 1.5 * best[0]);
}

}  // namespace

TEST_CASE("Two threads are not slower than one with two busy loops on the cores", "[threads][contention]") {
  const fs::path dir = fs::path(WAM_BINARY_DIR) / ("thread_contention_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
  const BusyLoops busy;
  // Small blocks (--memory 64K): thousands of blocks per basis, each a hand-off between threads.
  check_two_threads_not_slower("basis " + example + " -k 4 --memory 64K --layers 0-3 -o " + (dir / "basis.h5").string(), 3);
  check_two_threads_not_slower("separability " + example + " -o " + (dir / "sep").string(), 3);
  fs::remove_all(dir);
}
