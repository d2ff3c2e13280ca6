// Every command that opens a dump validates it in a child process first (cli/contained_open.hpp):
// the fuzzer's crafted files, which crash or hang HDF5 1.10 in-process, end as one line and exit 5
// (or a clean exit 1), never a signal or a hang; --trusted skips the child.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>

#include "cli_runner.hpp"

namespace {

const std::string corpus = std::string(WAM_BINARY_DIR) + "/bad_dumps/";
const std::string report = std::string(WAM_BINARY_DIR) + "/containment_report";
const std::vector<std::string> dump_commands = {"inspect", "separability", "pairwise", "groups", "predict", "basis -k 2",
                                                "analyze -o " + report};

// The fuzzer's findings (tests/faults/fuzz/, copied from the fault campaign) and the two damaged
// global heaps of the bad-input corpus.
std::vector<std::string> crafted_files() {
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(WAM_SOURCE_DIR) + "/tests/faults/fuzz"))
    files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  files.push_back(corpus + "heap_crash.h5");
  files.push_back(corpus + "heap_hang.h5");
  return files;
}

// The command under `timeout`: a hang of the process itself ends as 124, a signal as 128 + n.
CliResult run_bounded(const std::string& args, const std::string& environment = "") {
  return run_cli(args, environment + "timeout -s KILL 30 ");
}

void expect_contained(const std::string& args) {
  const CliResult result = run_bounded(args);
  INFO("command: " << args << "\nexit " << result.exit_code << ", stderr: " << result.err);
  CHECK((result.exit_code == 1 || result.exit_code == 5));
  CHECK(count_lines(result.err) == 1);
  CHECK(result.err.find("wam-separability: error: ") == 0);
  if (result.exit_code == 5)
    CHECK((result.err.find(": error: crashed while reading ") != std::string::npos ||
           result.err.find(": error: hung while reading ") != std::string::npos));
}

}  // namespace

TEST_CASE("containment: inspect and separability contain every crafted file", "[containment]") {
  for (const auto& file : crafted_files()) {
    expect_contained("inspect --timeout 1 " + file);
    expect_contained("separability --timeout 1 " + file);
  }
}

TEST_CASE("containment: every command that opens a dump contains HDF5's crash", "[containment]") {
  const std::string crash = std::string(WAM_SOURCE_DIR) + "/tests/faults/fuzz/crash-6b93ebda781f9bc7a95a5e4c78d61b9f548b9760";
  for (const auto& command : dump_commands) {
    const CliResult result = run_bounded(command + " " + crash);
    INFO(command << ": " << result.err);
    CHECK(result.exit_code == 5);
    CHECK(result.err == "wam-separability: error: crashed while reading " + crash + ":/ (signal 11)\n");
  }
}

TEST_CASE("containment: a hang in the validating child is stopped after --timeout", "[containment]") {
  const CliResult hang = run_bounded("basis --timeout 1 " + corpus + "heap_hang.h5");
  CHECK(hang.exit_code == 5);
  CHECK(hang.err == "wam-separability: error: hung while reading " + corpus + "heap_hang.h5:/ (no progress for 1 s; stopped; --timeout S waits longer)\n");
}

TEST_CASE("containment: --trusted opens in-process, without the child", "[containment]") {
  // The test hook crashes the validating child: only a run that forks one notices.
  const std::string crash_child = "WAM_TEST_CRASH_IN_VALIDATION_CHILD=1 ";
  const std::string good = corpus + "good.h5";
  for (const auto& command : dump_commands) {
    const CliResult contained = run_bounded(command + " " + good, crash_child);
    INFO(command << ": " << contained.err);
    CHECK(contained.exit_code == 5);
    CHECK(contained.err == "wam-separability: error: crashed while reading " + good + ":/ (signal 11)\n");
    const CliResult trusted = run_bounded(command + " --trusted " + good, crash_child);
    INFO(trusted.err);
    CHECK(trusted.exit_code == 0);
  }
}

TEST_CASE("containment: bad --timeout and --trusted with --deep are usage errors", "[containment]") {
  for (const std::string args : {"separability --timeout 0", "basis --timeout -1", "inspect --timeout nan", "inspect --deep --trusted"}) {
    const CliResult result = run_bounded(args + " " + corpus + "good.h5");
    INFO(args << ": " << result.err);
    CHECK(result.exit_code == 2);
    CHECK(count_lines(result.err) == 1);
  }
}
