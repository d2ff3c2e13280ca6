// Issue 12, item 12: on shared nodes other processes hold the cores. Under that contention the
// outputs of --threads 1 and --threads 2 must still be byte-identical (a descheduled thread may
// slow the others, never change what they compute). How much slower two threads are under load
// is a timing, measured by bench/thread_contention_bench.py, not asserted here.
#include <catch2/catch.hpp>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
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

std::string bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs `command -o DIR/threads_<n>/<file> --threads n` for n = 1, 2 and compares the files.
void check_same_output_under_load(const fs::path& dir, const std::string& command, const std::string& file) {
  std::string outputs[2];
  for (const int threads : {1, 2}) {
    const fs::path out = dir / ("threads_" + std::to_string(threads));
    fs::create_directories(out);
    const std::string args = command + " --threads " + std::to_string(threads) + " -o " + (out / file).string();
    const auto result = run_cli(args);
    INFO(args << "\n" << result.err);
    REQUIRE(result.exit_code == 0);
    outputs[threads - 1] = bytes_of(out / file);
  }
  INFO(command);
  CHECK(outputs[0] == outputs[1]);
}

}  // namespace

TEST_CASE("Outputs under two busy loops on the cores are the same for one and two threads", "[threads][contention]") {
  const fs::path dir = fs::path(WAM_BINARY_DIR) / ("thread_contention_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
  const BusyLoops busy;
  // Small blocks (--memory 64K): thousands of blocks per basis, each a hand-off between threads.
  check_same_output_under_load(dir, "basis " + example + " -k 4 --memory 64K --layers 0-3", "basis.h5");
  check_same_output_under_load(dir, "separability " + example, "sep.csv");
  fs::remove_all(dir);
}
