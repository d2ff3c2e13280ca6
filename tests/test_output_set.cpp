// A run's files are one set (io::OutputSet): a file-size limit of 1 to 4096 KiB, a full disk or
// SIGINT / SIGTERM / SIGHUP in the write phase leaves all of them new or all of them as before,
// never a mix, and no temporary; every file of a set carries the same run id.
#include <catch2/catch.hpp>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <thread>

#include "cli_runner.hpp"

namespace fs = std::filesystem;

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";

std::string fresh_dir(const std::string& name) { return fresh_test_dir("output_set_" + name); }

}  // namespace

namespace {

using FileSet = std::map<std::string, std::string>;  // file name -> bytes; absent files are absent

// A command that writes, and the names of its set's files under OUT (a prefix, or a folder).
struct WritingCommand {
  std::string name;
  std::string before_output;                  // arguments before "-o OUT"
  std::string variant_a, variant_b;           // options that change every file of the set
  std::vector<std::string> suffixes;          // OUT + suffix
};

const std::string analyze_files[] = {"report.md", "separability.csv", "separability.json", "separability.h5",
                                     "separability_summary.csv", "pairwise.csv", "pairwise_best-layer.csv",
                                     "pairwise_mean.csv", "pairwise_best-cell.csv", "pairwise_pairs.csv",
                                     "pairwise.h5", "pairwise.json", "pairwise_transfer.csv", "pairwise_transfer-groups.csv",
                                     "groups.csv", "groups.json", "predict.csv", "predict.json", "predict_verdicts.csv"};

// The basis and dynamics files that dynamics, lqr and overlap read, made from the example in a
// folder of each command's own (CTest runs the test cases side by side), by make_result_inputs.
struct ResultInputs {
  std::string basis, dynamics;
};

ResultInputs result_inputs(const std::string& command) {
  const std::string dir = std::string(WAM_BINARY_DIR) + "/output_set_inputs_" + command;
  return {dir + "/basis.h5", dir + "/dynamics.h5"};
}

void make_result_inputs(const std::string& command) {
  if (command != "dynamics" && command != "lqr" && command != "overlap") return;
  fresh_test_dir("output_set_inputs_" + command);
  const ResultInputs made = result_inputs(command);
  REQUIRE(run_cli("basis " + example + " -k 2 --perturbations camera --tasks task_0 -o " + made.basis).exit_code == 0);
  REQUIRE(run_cli("dynamics " + example + " " + made.basis + " --perturbations camera --tasks task_0 -o " + made.dynamics).exit_code == 0);
}

std::vector<WritingCommand> writing_commands() {
  // A few permutations: every null column is written, at a small fraction of the default's cost; 4
  // tasks and 4 layers of the example: every file of each set is written (1 to 160 KB each, so the
  // limits below still cut inside the set), at a twentieth of the whole example's cost (pairwise: 6
  // task pairs, not 45; each run pays its contrasts' sign flips).
  const std::string metric = example + " --permutations 5 --tasks task_0,task_1,task_2,task_3 --layers 0-3 ";

  std::vector<std::string> analyze(std::begin(analyze_files), std::end(analyze_files));
  for (auto& name : analyze) name = "/" + name;
  return {{"separability", "separability " + metric, "-C 1", "-C 2", {".csv", ".json", ".h5", "_summary.csv"}},
          {"pairwise", "pairwise " + metric, "-C 1", "-C 2",
           {".csv", "_best-layer.csv", "_mean.csv", "_best-cell.csv", "_pairs.csv", ".h5", ".json", "_transfer.csv", "_transfer-groups.csv"}},
          {"groups", "groups " + metric, "-C 1", "-C 2", {".csv", ".json"}},
          {"predict", "predict " + metric, "-C 1", "-C 2", {".csv", ".json", "_verdicts.csv"}},
          {"analyze", "analyze " + metric, "-C 1", "-C 2", analyze},
          {"basis", "basis " + example + " -k 2 --layers 0-1 --perturbations camera", "--seed 1", "--seed 2", {""}},
          {"synth", "synth --n-tasks 4 --n-layers 6 --n-timesteps 2 --pairs 64 --dim 256 --groups none", "--seed 1", "--seed 2", {""}},
          {"dynamics", "dynamics " + example + " " + result_inputs("dynamics").basis + " --perturbations camera --tasks task_0", "--ridge 0.1",
           "--ridge 0.2", {""}},
          {"lqr", "lqr " + result_inputs("lqr").basis + " " + result_inputs("lqr").dynamics, "--q 1", "--q 2", {""}},
          {"overlap", "overlap " + result_inputs("overlap").dynamics + " " + result_inputs("overlap").dynamics + " --top 1", "--sources files",
           "--sources files --bases " + result_inputs("overlap").basis, {".csv", ".h5", ".json"}}};
}

std::string output_of(const WritingCommand& command, const std::string& dir) {
  const bool one_file = command.suffixes.size() == 1 && command.suffixes.front().empty();  // basis, synth, dynamics, lqr
  return dir + (command.name == "analyze" ? "/report" : one_file ? "/out.h5" : "/out");
}

std::string command_line(const WritingCommand& command, const std::string& dir, const std::string& variant) {
  return command.before_output + " " + variant + " -o " + output_of(command, dir);
}

FileSet snapshot(const WritingCommand& command, const std::string& dir) {
  FileSet files;
  for (const auto& suffix : command.suffixes) {
    const std::string path = output_of(command, dir) + suffix;
    if (fs::exists(path)) files[path] = read_whole_file(path);
  }
  return files;
}

void restore(const FileSet& files) {
  for (const auto& [path, bytes] : files) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << bytes;
  }
}

int temporaries_under(const std::string& dir) {
  int count = 0;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    count += entry.path().filename().string().find(".tmp-") != std::string::npos;
  return count;
}

// "same as A", "same as B" or "mixed" (also: a file missing from one but not the other).
std::string compare_sets(const FileSet& now, const FileSet& a, const FileSet& b) {
  if (now == a) return "A";
  if (now == b) return "B";
  std::string which;
  for (const auto& [path, bytes] : now) which += fmt::format(" {}={}", fs::path(path).filename().string(),
                                                              a.count(path) && a.at(path) == bytes ? "A" : b.count(path) && b.at(path) == bytes ? "B" : "?");
  return "mixed:" + which;
}

// The set's run ids, read from the CSVs' last column (the end of the first row) and the JSON
// fields: one distinct value expected.
std::set<std::string> run_ids(const FileSet& files) {
  std::set<std::string> ids;
  for (const auto& [path, bytes] : files) {
    if (const auto at = bytes.find("\"run_id\": \""); at != std::string::npos) ids.insert(bytes.substr(at + 11, 16));
    if (path.size() > 4 && path.compare(path.size() - 4, 4, ".csv") == 0) {
      const auto first_row_end = bytes.find('\n', bytes.find('\n') + 1);
      if (first_row_end != std::string::npos && first_row_end >= 16) ids.insert(bytes.substr(first_row_end - 16, 16));
    }
  }
  return ids;
}

// One line of error, after any warnings: every other line must be a warning.
int error_lines(const std::string& err) {
  int errors = 0;
  std::istringstream lines(err);
  for (std::string line; std::getline(lines, line);) {
    if (line.starts_with("wam-separability: error: ")) ++errors;
    else if (!line.starts_with("wam-separability: warning: ")) return -1;
  }
  return errors;
}

struct Run {
  int status = 0;
  std::string err;
};

Run run_limited(const std::string& args, const std::string& dir, int limit_kib) {
  const std::string err_path = dir + "/err.txt";
  const std::string command = fmt::format("sh -c 'ulimit -f {}; exec {} {} > /dev/null 2> {}'", limit_kib, WAM_CLI, args, err_path);
  Run run;
  run.status = std::system(command.c_str());
  run.err = read_whole_file(err_path);
  fs::remove(err_path);
  return run;
}

// Baselines A and B of a command in dir (A left in place), checked to differ in every file.
std::pair<FileSet, FileSet> baselines(const WritingCommand& command, const std::string& dir) {
  make_result_inputs(command.name);
  REQUIRE(run_cli(command_line(command, dir, command.variant_b)).exit_code == 0);
  const FileSet b = snapshot(command, dir);
  REQUIRE(run_cli(command_line(command, dir, command.variant_a)).exit_code == 0);
  const FileSet a = snapshot(command, dir);
  REQUIRE(a.size() == command.suffixes.size());
  REQUIRE(b.size() == a.size());
  for (const auto& [path, bytes] : a) REQUIRE(b.at(path) != bytes);
  CHECK(run_ids(a).size() <= 1);
  CHECK(run_ids(b).size() <= 1);
  return {a, b};
}

}  // namespace

namespace {

// Every limit from 1 to 4096 KiB on one command: exit 0 with set B whole, or exit 1 (one line,
// never a signal) with set A byte-identical; no temporary either way.
void check_file_size_limits(const std::string& name) {
  for (const auto& command : writing_commands()) {
    if (command.name != name) continue;
    {
      const std::string dir = fresh_dir("limit_" + command.name);
      const auto [a, b] = baselines(command, dir);
      for (int limit : {1, 4, 16, 64, 256, 1024, 4096}) {
        const Run run = run_limited(command_line(command, dir, command.variant_b), dir, limit);
        INFO(command.name << " under ulimit -f " << limit << ": " << run.err);
        REQUIRE(WIFEXITED(run.status));  // never a signal (SIGSEGV at exit, SIGXFSZ)
        const int code = WEXITSTATUS(run.status);
        CHECK((code == 0 || code == 1));
        const std::string state = compare_sets(snapshot(command, dir), a, b);
        CHECK(state == (code == 0 ? "B" : "A"));
        if (code == 1) {
          CHECK(error_lines(run.err) == 1);  // dynamics warns of poor fits on the example first
          CHECK(run.err.find("failed") + run.err.find("cannot write output") != 2 * std::string::npos);
        }
        CHECK(temporaries_under(dir) == 0);
        restore(a);
      }
    }
  }
}

}  // namespace

// One test case per command, so that CTest runs them side by side.
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on separability", "[safe_outputs][output_set]") { check_file_size_limits("separability"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on pairwise", "[safe_outputs][output_set]") { check_file_size_limits("pairwise"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on groups", "[safe_outputs][output_set]") { check_file_size_limits("groups"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on predict", "[safe_outputs][output_set]") { check_file_size_limits("predict"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on analyze", "[safe_outputs][output_set]") { check_file_size_limits("analyze"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on basis", "[safe_outputs][output_set]") { check_file_size_limits("basis"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on synth", "[safe_outputs][output_set]") { check_file_size_limits("synth"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on dynamics", "[safe_outputs][output_set]") { check_file_size_limits("dynamics"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on lqr", "[safe_outputs][output_set]") { check_file_size_limits("lqr"); }
TEST_CASE("output sets: file-size limits of 1 to 4096 KiB on overlap", "[safe_outputs][output_set]") { check_file_size_limits("overlap"); }

TEST_CASE("output sets: a full disk leaves the earlier set whole, exit 1", "[safe_outputs][output_set]") {
  if (std::system("unshare -m true > /dev/null 2>&1") != 0) {
    WARN("skipped: cannot make a private mount here (unshare -m needs CAP_SYS_ADMIN); the file-size limits stand in for it");
    return;
  }
  // Every command that writes, but pairwise, groups and predict: analyze's folder holds their
  // files, written by the same code (their file-size limits are tested above).
  for (const auto& command : writing_commands()) {
    if (command.name == "pairwise" || command.name == "groups" || command.name == "predict") continue;
    SECTION(command.name) {
      const std::string dir = fresh_dir("disk_" + command.name);
      const auto [a, b] = baselines(command, dir);
      std::size_t set_bytes = 0;
      for (const auto& [path, bytes] : a) set_bytes += bytes.size();
      // A private tmpfs that holds set A and, at some sizes, part of B's temporaries: both runs
      // happen inside it (synth records its -o in the dump, so A is made there too), and the
      // folder is copied out after each for the comparison.
      for (double room : {1.1, 1.4, 1.8}) {
        const std::string mount = dir + "/mnt", copy_a = dir + "/copy_a", copy_now = dir + "/copy_now";
        for (const auto& d : {mount, copy_a, copy_now}) fs::remove_all(d), fs::create_directories(d);
        const auto kib = static_cast<long>(room * static_cast<double>(set_bytes) / 1024) + 64;
        const std::string script = fmt::format(
            "mount -t tmpfs -o size={}k tmpfs {m} && {cli} {a} > /dev/null 2>&1 && cp -a {m}/. {ca}/ && "
            "({cli} {b} > /dev/null 2> {cn}/err.txt; echo $? > {cn}/code.txt); cp -a {m}/. {cn}/",
            kib, fmt::arg("m", mount), fmt::arg("cli", WAM_CLI), fmt::arg("a", command_line(command, mount, command.variant_a)),
            fmt::arg("b", command_line(command, mount, command.variant_b)), fmt::arg("ca", copy_a), fmt::arg("cn", copy_now));
        REQUIRE(std::system(("unshare -m sh -c '" + script + "'").c_str()) == 0);
        const int code = std::stoi(read_whole_file(copy_now + "/code.txt"));
        const std::string err = read_whole_file(copy_now + "/err.txt");
        INFO(command.name << " on a " << kib << " KiB disk: " << err);
        CHECK((code == 0 || code == 1));
        FileSet before, now;
        for (const auto& [path, bytes] : snapshot(command, copy_a)) before[path.substr(copy_a.size())] = bytes;
        for (const auto& [path, bytes] : snapshot(command, copy_now)) now[path.substr(copy_now.size())] = bytes;
        REQUIRE(before.size() == command.suffixes.size());
        REQUIRE(now.size() == before.size());
        if (code == 1) {
          CHECK(error_lines(err) == 1);
          CHECK(now == before);
        } else {
          for (const auto& [path, bytes] : now) CHECK(before.at(path) != bytes);  // entirely replaced
          CHECK(run_ids(now).size() <= 1);
        }
        CHECK(temporaries_under(copy_now) == 0);
      }
    }
  }
}

// The second campaign's reproduction (issue 26, item 6): a dump fills a small disk, a little more is
// taken, and synth writes a second dump over it. It exited 0 and replaced the dump with one that
// stored none of its chunks (the chunks written at the datasets' close failed unchecked).
TEST_CASE("output sets: synth on a full disk exits 1 and keeps the earlier dump", "[safe_outputs][output_set]") {
  if (std::system("unshare -m true > /dev/null 2>&1") != 0) {
    WARN("skipped: cannot make a private mount here (unshare -m needs CAP_SYS_ADMIN)");
    return;
  }
  const std::string dir = fresh_dir("disk_synth_r2"), mount = dir + "/mnt", copy = dir + "/copy";
  fs::create_directories(mount), fs::create_directories(copy);
  const std::string synth = fmt::format("{} synth --n-tasks 3 --groups none --n-layers 4 --dim 256 -o {}/s.h5", WAM_CLI, mount);
  const std::string script = fmt::format(
      "mount -t tmpfs -o size=4500k tmpfs {m} && {s} > /dev/null 2>&1 && cp {m}/s.h5 {c}/a.h5 && "
      "dd if=/dev/zero of={m}/fill bs=1k count=500 2> /dev/null; {s} --seed 9 > /dev/null 2> {c}/err.txt; echo $? > {c}/code.txt; "
      "cp {m}/s.h5 {c}/now.h5; ls -a {m} > {c}/listing.txt",
      fmt::arg("m", mount), fmt::arg("s", synth), fmt::arg("c", copy));
  REQUIRE(std::system(("unshare -m sh -c '" + script + "'").c_str()) == 0);
  const std::string err = read_whole_file(copy + "/err.txt");
  INFO(err);
  CHECK(std::stoi(read_whole_file(copy + "/code.txt")) == 1);
  CHECK(count_lines(err) == 1);
  CHECK(read_whole_file(copy + "/now.h5") == read_whole_file(copy + "/a.h5"));
  CHECK(read_whole_file(copy + "/listing.txt").find(".tmp-") == std::string::npos);
}

TEST_CASE("output sets: SIGINT, SIGTERM and SIGHUP in the write phase never leave a mixed set (52 seeded trials)", "[safe_outputs][output_set]") {
  std::mt19937 random(12);
  const int signals[] = {SIGINT, SIGTERM, SIGHUP};
  int trial = 0, stopped = 0;
  for (const auto& command : writing_commands()) {
    if (command.name != "separability" && command.name != "pairwise") continue;
    const std::string dir = fresh_dir("signals_" + command.name);
    const auto [a, b] = baselines(command, dir);
    for (int i = 0; i < 26; ++i, ++trial) {
      restore(a);
      const int signal_number = signals[trial % 3];
      const pid_t child = ::fork();
      REQUIRE(child >= 0);
      if (child == 0) {
        ::setenv("WAM_TEST_WRITE_DELAY_MS", "15", 1);  // widens the write phase (README, "Outputs")
        std::freopen("/dev/null", "w", stdout);
        std::freopen("/dev/null", "w", stderr);
        const std::string line = std::string(WAM_CLI) + " " + command_line(command, dir, command.variant_b);
        ::execl("/bin/sh", "sh", "-c", ("exec " + line).c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
      }
      // The write phase begins with the first temporary; the signal comes 0-70 ms into it.
      int status = 0;
      bool exited = false;
      for (int wait = 0; wait < 20000 && temporaries_under(dir) == 0; ++wait) {
        if (::waitpid(child, &status, WNOHANG) == child) {
          exited = true;
          break;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
      if (!exited) {
        std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 70)(random)));
        ::kill(child, signal_number);
        REQUIRE(::waitpid(child, &status, 0) == child);
      }
      const bool killed = WIFSIGNALED(status);
      INFO(command.name << " trial " << trial << ", signal " << signal_number << ": status " << status);
      CHECK(((WIFEXITED(status) && WEXITSTATUS(status) == 0) || (killed && WTERMSIG(status) == signal_number)));
      stopped += killed;
      const std::string state = compare_sets(snapshot(command, dir), a, b);
      CHECK((state == "A" || state == "B"));
      CHECK(temporaries_under(dir) == 0);
    }
  }
  CHECK(trial == 52);
  CHECK(stopped >= 26);  // most trials stop the run in its write phase
  WARN(fmt::format("{} of {} runs stopped by the signal, the others finished first", stopped, trial));
}

TEST_CASE("output sets: -o naming one of the files (out/x.csv) is the prefix out/x, not out/x.csv.csv", "[output_set]") {
  const std::string dir = fresh_dir("prefix_with_suffix");
  const CliResult separability = run_cli("separability " + example + " --permutations 0 --tasks task_0 --layers 0 -o " + dir + "/x.csv");
  INFO(separability.err);
  REQUIRE(separability.exit_code == 0);
  for (const char* name : {"x.csv", "x.json", "x.h5", "x_summary.csv"}) CHECK(std::filesystem::exists(dir + "/" + name));
  CHECK_FALSE(std::filesystem::exists(dir + "/x.csv.csv"));
  const CliResult pairwise = run_cli("pairwise " + example + " --permutations 0 --tasks task_0,task_1 --layers 0 -o " + dir + "/p.h5");
  INFO(pairwise.err);
  REQUIRE(pairwise.exit_code == 0);
  CHECK(std::filesystem::exists(dir + "/p.csv"));
  CHECK_FALSE(std::filesystem::exists(dir + "/p.h5.csv"));
}
