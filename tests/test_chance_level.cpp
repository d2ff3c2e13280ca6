// Chance level (permutation null, p- and q-values) and held-out loss of `separability`: checked
// against a straightforward numpy / scikit-learn re-implementation of the whole metric
// (tests/reference/chance_reference.py), permutation by permutation from the exported labels and
// fold by fold from the exported folds, on synth dumps (sign-flip null) and on an h5py dump with
// unequal sides and reused explicit pairs (label-permutation null). The reference must also catch
// deliberate errors in the tool's outputs and in itself.
#include <catch2/catch.hpp>
#include <filesystem>
#include <string>

#include "cli_runner.hpp"

namespace {

std::string work_dir() {
  const auto dir = std::filesystem::path(WAM_BINARY_DIR) / "test_chance_level";
  std::filesystem::create_directories(dir);
  return dir.string();
}

int reference(const std::string& args) {
  const std::string command =
      std::string(WAM_PYTHON) + " " + WAM_SOURCE_DIR + "/tests/reference/chance_reference.py " + args;
  return std::system(command.c_str());
}

// Runs separability with the null and CV on `dump`, writing OUT.{csv,h5,json}; returns OUT.
std::string separability(const std::string& dump, const std::string& out, int seed) {
  std::filesystem::remove(out + ".h5");
  const CliResult result = run_cli("separability " + dump + " -o " + out +
                                   " --permutations 30 --cv 4 --save-null --threads 2 --seed " + std::to_string(seed));
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  REQUIRE(std::filesystem::exists(out + ".csv"));
  REQUIRE(std::filesystem::exists(out + ".h5"));
  return out;
}

std::string synth(const std::string& name, const std::string& extra) {
  const std::string dump = work_dir() + "/" + name + ".h5";
  std::filesystem::remove(dump);
  const CliResult result = run_cli("synth -o " + dump +
                                   " --n-tasks 2 --n-layers 2 --n-timesteps 2 --pairs 12 --dim 64 --seed 3 --groups '0;1' " + extra);
  INFO(result.err);
  REQUIRE(result.exit_code == 0);
  return dump;
}

// N+ != N- (cyclic pairs), shuffled explicit pairs (a matching) and explicit pairs reusing samples.
// Each test case writes its own files (CTest may run them in parallel).
std::string label_permutation_dump(const std::string& name) {
  const std::string dump = work_dir() + "/" + name + ".h5";
  std::filesystem::remove(dump);
  REQUIRE(reference("make-dump " + dump) == 0);
  return dump;
}

}  // namespace

TEST_CASE("sign-flip null and CV loss of synth dumps match numpy and scikit-learn", "[chance][reference]") {
  const std::string signal = synth("signal", "");
  CHECK(reference("check " + signal + " " + separability(signal, work_dir() + "/signal_out", 5)) == 0);
  const std::string noise = synth("noise", "--strength 0");
  CHECK(reference("check " + noise + " " + separability(noise, work_dir() + "/noise_out", 5)) == 0);
}

TEST_CASE("label-permutation null of unequal sides and reused pairs matches numpy and scikit-learn", "[chance][reference]") {
  const std::string dump = label_permutation_dump("label_permutation");
  CHECK(reference("check " + dump + " " + separability(dump, work_dir() + "/label_permutation_out", 9)) == 0);
}

TEST_CASE("the chance reference catches deliberate errors in the tool outputs and in itself", "[chance][reference]") {
  const std::string dump = label_permutation_dump("self_test");
  CHECK(reference("self-test " + dump + " " + separability(dump, work_dir() + "/self_test_out", 9)) == 0);
}
