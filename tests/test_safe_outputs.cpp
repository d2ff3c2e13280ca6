// Outputs are atomic and never clobber an input: refused when -o names an input (also through
// a symlink), a write that fails (file-size limit) leaves the earlier output byte-identical and
// no temporary, and SIGTERM removes the live temporaries before the process dies of it; -o is
// checked before anything runs. (A run's files as one set: test_output_set.cpp.)
#include <catch2/catch.hpp>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>

#include "cli_runner.hpp"

namespace fs = std::filesystem;

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";

std::string fresh_dir(const std::string& name) { return fresh_test_dir("safe_outputs_" + name); }

int temporaries_in(const std::string& dir) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(dir)) count += entry.path().filename().string().find(".tmp-") != std::string::npos;
  return count;
}

void expect_refused(const std::string& args, const std::string& input) {
  const std::string before = read_whole_file(input);
  const CliResult result = run_cli(args);
  INFO(args << "\n" << result.err);
  CHECK(result.exit_code == 1);
  CHECK(count_lines(result.err) == 1);
  CHECK(result.err.find("-o ") != std::string::npos);
  CHECK(result.err.find("would overwrite the input") != std::string::npos);
  CHECK(read_whole_file(input) == before);
}

}  // namespace

TEST_CASE("safe outputs: -o naming an input is refused", "[safe_outputs]") {
  const std::string dir = fresh_dir("same");
  fs::copy_file(example, dir + "/in.h5");
  fs::create_symlink(dir + "/in.h5", dir + "/alias.h5");
  expect_refused("separability " + dir + "/in.h5 -o " + dir + "/in", dir + "/in.h5");
  expect_refused("separability " + dir + "/in.h5 -o " + dir + "/alias", dir + "/in.h5");   // output is a symlink to the input
  expect_refused("separability " + dir + "/alias.h5 -o " + dir + "/in", dir + "/in.h5");   // input is a symlink
  expect_refused("pairwise " + dir + "/in.h5 -o " + dir + "/./in", dir + "/in.h5");
  expect_refused("basis " + dir + "/in.h5 -k 2 -o " + dir + "/alias.h5", dir + "/in.h5");
  CHECK(temporaries_in(dir) == 0);
}

TEST_CASE("safe outputs: a full disk fails cleanly and keeps the earlier output", "[safe_outputs]") {
  const std::string dir = fresh_dir("full");
  const std::string prefix = dir + "/out";
  REQUIRE(run_cli("separability " + example + " -o " + prefix).exit_code == 0);
  const std::string csv = read_whole_file(prefix + ".csv"), json = read_whole_file(prefix + ".json"),
                    h5 = read_whole_file(prefix + ".h5");
  REQUIRE(csv.size() > 64 * 1024);
  // A file-size limit of 64 blocks (32 or 64 KiB) stands in for a full disk.
  const std::string command = "sh -c 'ulimit -f 64; exec " + std::string(WAM_CLI) + " separability " + example + " -o " +
                              prefix + " > /dev/null 2> " + dir + "/err.txt'";
  const int status = std::system(command.c_str());
  const std::string err = read_whole_file(dir + "/err.txt");
  INFO(err);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) != 0);
  // One error line, after the example's one warning (its rows' flat spectra: docs/method.md).
  CHECK(count_lines(err) == 2);
  CHECK(err.rfind("wam-separability: warning: ", 0) == 0);
  CHECK(err.find("cannot write output") != std::string::npos);
  CHECK(read_whole_file(prefix + ".csv") == csv);
  CHECK(read_whole_file(prefix + ".json") == json);
  CHECK(read_whole_file(prefix + ".h5") == h5);
  CHECK(temporaries_in(dir) == 0);
}

TEST_CASE("safe outputs: SIGTERM removes the temporaries", "[safe_outputs]") {
  const std::string dir = fresh_dir("signal");
  // synth writes its dump to a temporary for its whole run: stop it half way.
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    std::freopen("/dev/null", "w", stderr);
    ::execl(WAM_CLI, WAM_CLI, "synth", "-o", (dir + "/big.h5").c_str(), "--n-tasks", "4", "--n-layers", "28", "--n-timesteps",
            "5", "--pairs", "200", "--dim", "1024", "--groups", "none", "--no-checksum", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  bool seen = false;
  for (int i = 0; i < 3000 && !seen; ++i) {
    seen = temporaries_in(dir) > 0;
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CHECK(seen);
  ::kill(child, SIGTERM);
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGTERM);
  CHECK(temporaries_in(dir) == 0);
  CHECK(!fs::exists(dir + "/big.h5"));
}

TEST_CASE("safe outputs: SIGTERM during separability exits non-zero and leaves no temporary", "[safe_outputs]") {
  const std::string dir = fresh_dir("signal_sep");
  REQUIRE(run_cli("synth -o " + dir + "/in.h5 --n-tasks 10 --n-layers 12 --n-timesteps 3 --pairs 64 --dim 256").exit_code == 0);
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    ::execl(WAM_CLI, WAM_CLI, "separability", (dir + "/in.h5").c_str(), "-o", (dir + "/out").c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  int status = 0;
  if (::waitpid(child, &status, WNOHANG) == child) {
    WARN("separability finished before the signal; only the temporaries are checked");
  } else {
    ::kill(child, SIGTERM);
    REQUIRE(::waitpid(child, &status, 0) == child);
    CHECK(!(WIFEXITED(status) && WEXITSTATUS(status) == 0));
  }
  CHECK(temporaries_in(dir) == 0);
}

// ---- A run's outputs are one set: all new, or all as before (issue 12, items 2, 3 and 13) ----

TEST_CASE("safe outputs: -o refuses an empty name, a folder for a prefix and a device, before anything runs", "[safe_outputs]") {
  const std::string dir = fresh_dir("option");
  auto refused = [&](const std::string& args, const std::string& expected) {
    const CliResult result = run_cli(args);
    INFO(args << "\n" << result.err);
    CHECK(result.exit_code == 2);
    CHECK(count_lines(result.err) == 1);
    CHECK(result.err.find(expected) != std::string::npos);
  };
  refused("separability " + example + " -o ''", "-o: empty output name");
  refused("pairwise " + example + " -o ''", "-o: empty output name");
  refused("analyze " + example + " -o ''", "-o: empty output name");
  refused("synth -o ''", "-o: empty output name");
  refused("separability " + example + " -o " + dir + "/", "names a folder");
  refused("groups " + example + " -o " + dir + "/.", "names a folder");
  refused("basis " + example + " -k 2 -o " + dir + "/", "names a folder");
  refused("separability " + example + " -o /dev/null", "is a character device");
  refused("basis " + example + " -k 2 -o /dev/null", "is a character device");
  refused("predict " + example + " -o " + dir + "/missing/out", "does not exist");
  CHECK(fs::is_empty(dir));
  CHECK(!fs::exists("/dev/null.csv"));
  // analyze's -o is a folder: a trailing slash names it (2 tasks, 2 layers, 5 permutations: the
  // folder's name is the point, not the numbers).
  const CliResult analyze = run_cli("analyze " + example + " --permutations 5 --tasks task_0,task_1 --layers 0-1 -o " + dir + "/report/");
  CHECK(analyze.exit_code == 0);
  CHECK(fs::exists(dir + "/report/report.md"));
}
