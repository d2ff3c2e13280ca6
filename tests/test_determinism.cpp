// Determinism (issue #6): the same input and seed give byte-identical outputs (CSV, JSON,
// Markdown, HDF5 and what is printed) over repeated runs and over --threads 1, 2 and 4, for every
// command that writes files, and synth gives the same dump for the same seed.
#include <catch2/catch.hpp>
#include <filesystem>
#include <map>

#include "cli_runner.hpp"

namespace {

namespace fs = std::filesystem;

std::string work_dir() {
  const auto dir = fs::path(WAM_BINARY_DIR) / "test_determinism";
  fs::create_directories(dir);
  return dir.string();
}

// Runs the CLI in `dir` (relative output names, so that no output can differ by its own path);
// stdout and stderr go to dir/stdout.txt and dir/stderr.txt. Returns the exit code.
int run_in(const std::string& dir, const std::string& args) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  const int status = std::system(("cd " + dir + " && " + WAM_CLI + " " + args + " > stdout.txt 2> stderr.txt").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Every file under dir, by relative name.
std::map<std::string, std::string> files_under(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& item : fs::recursive_directory_iterator(dir))
    if (item.is_regular_file()) files[fs::relative(item.path(), dir).string()] = read_whole_file(item.path().string());
  return files;
}

const std::string synth_args = "synth -o dump.h5 --n-tasks 4 --n-layers 4 --n-timesteps 2 --pairs 12 --dim 32 --rows 3 "
                               "--groups 0,1 --dtype float16 --seed 5";

// The input of every command below: made once per process.
const std::string& dump() {
  static const std::string path = [] {
    const std::string dir = work_dir() + "/input";
    REQUIRE(run_in(dir, synth_args) == 0);
    return dir + "/dump.h5";
  }();
  return path;
}

}  // namespace

TEST_CASE("synth: the same seed gives the same dump, byte for byte", "[determinism]") {
  std::map<std::string, std::string> first;
  for (const char* run : {"a", "b"}) {
    const std::string dir = work_dir() + "/synth_" + run;
    REQUIRE(run_in(dir, synth_args) == 0);
    auto files = files_under(dir);
    REQUIRE(files.count("dump.h5") == 1);
    if (first.empty()) first = files;
    else CHECK(files == first);
  }
  const std::string other = work_dir() + "/synth_other_seed";
  REQUIRE(run_in(other, synth_args + "0") == 0);  // --seed 50
  CHECK(files_under(other)["dump.h5"] != first["dump.h5"]);
}

TEST_CASE("every command's outputs are byte-identical over repeated runs and --threads 1, 2, 4", "[determinism]") {
  const std::vector<std::pair<std::string, std::string>> commands = {
      {"separability", "separability " + dump() + " -o sep"},
      {"pairwise", "pairwise " + dump() + " -o pairwise"},
      {"groups", "groups " + dump() + " -o groups"},
      {"predict", "predict " + dump() + " -o predict"},
      {"analyze", "analyze " + dump() + " -o report"},
      {"basis", "basis " + dump() + " -k 4 --memory 16K --layer-groups 0-1,2-3 -o basis.h5"},
      {"inspect", "inspect --json --digest " + dump()},
  };
  for (const auto& [name, args] : commands) {
    std::map<std::string, std::string> first;
    int run = 0;
    for (const int threads : {1, 2, 4, 4, 1}) {  // each count, and 4 and 1 once more
      INFO(name << " --threads " << threads << " (run " << run << ")");
      const std::string dir = work_dir() + "/" + name + "_" + std::to_string(run++);
      const bool takes_threads = name != "inspect";
      REQUIRE(run_in(dir, args + (takes_threads ? " --threads " + std::to_string(threads) : "")) == 0);
      const auto files = files_under(dir);
      CHECK(files.size() >= (name == "inspect" ? 2u : 3u));  // stdout, stderr and the outputs
      if (first.empty()) {
        first = files;
        continue;
      }
      for (const auto& [file, bytes] : first) {
        INFO(file);
        REQUIRE(files.count(file) == 1);
        CHECK((files.at(file) == bytes));
      }
      CHECK(files.size() == first.size());
    }
  }
}
