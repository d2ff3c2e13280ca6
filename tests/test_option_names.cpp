// One name for one option in every command (README.md, "Selecting what to analyse"): the help
// shows the current names only (-C and -k as short options, no "[ --C ]"), and the renamed
// spellings still work, with one warning line each.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "cli_runner.hpp"

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
const std::vector<std::string> kSelecting = {"separability", "pairwise", "groups", "predict", "analyze", "basis", "dynamics"};

std::string help_of(const std::string& command) {
  const CliResult result = run_cli(command + " --help");
  REQUIRE(result.exit_code == 0);
  return result.out;
}

bool has_line_starting(const std::string& text, const std::string& start) {
  return text.starts_with(start) || text.find("\n" + start) != std::string::npos;
}

}  // namespace

TEST_CASE("option names: every command spells the selection options alike, synth's counts are --n-*", "[option_names]") {
  for (const auto& command : kSelecting) {
    INFO(command);
    const std::string help = help_of(command);
    for (const std::string option : {"--perturbations arg", "--tasks arg", "--layers arg", "--timesteps arg", "--timestep-index arg"})
      CHECK(has_line_starting(help, "  " + option));
    CHECK(help.find("--perturbation ") == std::string::npos);
    CHECK(help.find("[ --C ]") == std::string::npos);
    CHECK(help.find("[ --k ]") == std::string::npos);
  }
  for (const std::string command : {"separability", "pairwise", "groups", "predict", "analyze"})
    CHECK(has_line_starting(help_of(command), "  -C arg (=10) "));
  CHECK(has_line_starting(help_of("basis"), "  -k arg (=64) "));
  const std::string synth = help_of("synth");
  for (const std::string option : {"--n-tasks arg (=10)", "--n-layers arg (=28)", "--n-timesteps arg (=5)", "--perturbations arg"})
    CHECK(has_line_starting(synth, "  " + option));
  for (const std::string old : {"  --tasks", "  --layers", "  --timesteps"}) CHECK(synth.find(old) == std::string::npos);
}

TEST_CASE("option names: the old spellings still work, with one warning line each", "[option_names]") {
  const std::string dir = fresh_test_dir("option_names");
  const std::string run = "separability " + example + " --trusted --permutations 0 --tasks task_0 --layers 0-1 ";
  const CliResult current = run_cli(run + "--perturbations camera -C 3");
  const CliResult old = run_cli(run + "--perturbation camera --C 3");
  const CliResult old_equals = run_cli(run + "--perturbation=camera --C=3");
  REQUIRE(current.exit_code == 0);
  CHECK(old.exit_code == 0);
  CHECK(old.out == current.out);
  CHECK(old_equals.out == current.out);
  CHECK(current.err.find("is now") == std::string::npos);
  for (const auto* result : {&old, &old_equals}) {
    CHECK(result->err.find("wam-separability: warning: separability --perturbation is now --perturbations") != std::string::npos);
    CHECK(result->err.find("wam-separability: warning: separability --C is now -C") != std::string::npos);
    CHECK(count_lines(result->err) == count_lines(current.err) + 2);
  }

  const std::string basis = "basis " + example + " --trusted --tasks task_0 --layers 0 --perturbations camera ";
  const CliResult k_current = run_cli(basis + "-k 2");
  const CliResult k_old = run_cli(basis + "--k 2");
  REQUIRE(k_current.exit_code == 0);
  CHECK(k_old.out == k_current.out);
  CHECK(k_old.err.find("basis --k is now -k") != std::string::npos);

  const CliResult synth = run_cli("synth -o " + dir + "/old.h5 --tasks 2 --layers 3 --timesteps 2 --pairs 4 --dim 24 --groups 0,1");
  CHECK(synth.exit_code == 0);
  CHECK(count_lines(synth.err) == 3);
  for (const std::string name : {"tasks", "layers", "timesteps"})
    CHECK(synth.err.find("synth --" + name + " is now --n-" + name) != std::string::npos);
  const CliResult inspect = run_cli("inspect --trusted " + dir + "/old.h5");
  CHECK(inspect.out.find("layers         3: 0 1 2") != std::string::npos);
  CHECK(inspect.out.find("timesteps      2:") != std::string::npos);
  CHECK(inspect.out.find("camera (2 tasks)") != std::string::npos);
  // After "--" nothing is an option: no rewriting there.
  const CliResult positional = run_cli("separability --trusted -- --perturbation");
  CHECK(positional.err.find("is now") == std::string::npos);
}
