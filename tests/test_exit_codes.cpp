// Exit codes (README, "Exit codes"): a bad option value is a usage error, exit 2, with one line on
// stderr naming the option, whether the value is wrong on its own (--scale foo) or for the dump
// given (--tasks nosuch, -k above D); exit 1 stays for files and their contents. A table of every
// bad usage the fault campaign tried and the others found in each command's --help.
#include <catch2/catch.hpp>

#include <filesystem>

#include "cli_runner.hpp"

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
const std::string synth_out = std::string(WAM_BINARY_DIR) + "/exit_codes_synth.h5";

struct BadUsage {
  std::string args;    // after the executable
  std::string option;  // named on the one line
};

void expect_usage_error(const BadUsage& bad) {
  const CliResult result = run_cli(bad.args, "timeout -s KILL 60 ");
  INFO("command: " << bad.args << "\nexit " << result.exit_code << ", stderr: " << result.err);
  CHECK(result.exit_code == 2);
  CHECK(count_lines(result.err) == 1);
  CHECK(result.err.find("wam-separability: error: ") == 0);
  CHECK(result.err.find(bad.option) != std::string::npos);
  CHECK(result.out.empty());
}

}  // namespace

TEST_CASE("exit codes: synth refuses bad option values with exit 2 and writes nothing", "[exit_codes]") {
  const std::vector<BadUsage> table = {
      {"--n-tasks 0", "--n-tasks"},     {"--n-tasks 1000000", "--n-tasks"}, {"--n-tasks x", "--n-tasks"},
      {"--n-layers 0", "--n-layers"},   {"--n-timesteps 0", "--n-timesteps"}, {"--pairs 0", "--pairs"},
      {"--pairs -3", "--pairs"},        {"--dim 0", "--dim"},            {"--dim 10", "--dim"},
      {"--rows -1", "--rows"},          {"--rows 100000000", "--rows"},  {"--pairs 2000000000", "--pairs"},
      {"--strength -1", "--strength"},  {"--strength nan", "--strength"}, {"--dtype int8", "--dtype"},
      {"--groups 0,0", "--groups"},     {"--groups x", "--groups"},      {"--n-tasks 3 --groups 0,5", "--groups"},
      {"--perturbations ''", "--perturbations"}, {"--perturbations a/b", "--perturbations"},
      {"--model ''", "--model"},        {"--module ''", "--module"},     {"--seed -1", "--seed"},
      {"--seed x", "--seed"},           {"--bogus", "--bogus"},
  };
  std::filesystem::remove(synth_out);
  for (const auto& bad : table) {
    expect_usage_error({"synth -o " + synth_out + " " + bad.args, bad.option});
    CHECK(!std::filesystem::exists(synth_out));
  }
  expect_usage_error({"synth --n-tasks 2", "--output"});
}

TEST_CASE("exit codes: the metric commands refuse bad option values with exit 2", "[exit_codes]") {
  const std::vector<BadUsage> metric = {
      {"--scale foo", "--scale"},          {"-C 0", "-C"},                      {"-C -1", "-C"},
      {"-C abc", "-C"},                    {"--components 0", "--components"},  {"--components 17", "--components"},
      {"--threads 0", "--threads"},        {"--threads 257", "--threads"},      {"--svm-tolerance 0", "--svm-tolerance"},
      {"--svm-tolerance 1", "--svm-tolerance"}, {"--layers x", "--layers"},     {"--layers 5-2", "--layers"},
      {"--layers 99", "--layers"},         {"--timesteps x", "--timesteps"},    {"--timesteps 0.5", "--timesteps"},
      {"--tasks nosuch", "--tasks"},       {"--perturbations nosuch", "--perturbations"}, {"--seed -1", "--seed"},
      {"--timeout 0", "--timeout"},        {"--timeout -1", "--timeout"},       {"--bogus", "--bogus"},
      {"--permutations -1", "--permutations"}, {"--permutations x", "--permutations"}, {"--cv 1", "--cv"},
      {"--cv -2", "--cv"},                 {"--cv 101", "--cv"},                {"--alpha 0", "--alpha"},
      {"--alpha 1", "--alpha"},            {"--alpha nan", "--alpha"},          {"--layers 20-27", "--layers"},
      {"--timestep-index x", "--timestep-index"}, {"--timestep-index 2-0", "--timestep-index"},
      {"--timestep-index 3", "--timestep-index"}, {"--timestep-index 5-9", "--timestep-index"},
      {"--timestep-index 0 --timesteps 0", "--timestep-index"},
  };
  for (const auto& bad : metric) expect_usage_error({"separability " + example + " " + bad.args, bad.option});
  // The other metric commands share these options (cli/metric_options); one of each kind of check:
  // parsed by program_options, checked alone, checked against the dump.
  const std::vector<BadUsage> shared = {{"--scale foo", "--scale"}, {"-C 0", "-C"}, {"--threads x", "--threads"},
                                        {"--layers 99", "--layers"}, {"--tasks nosuch", "--tasks"}, {"--seed -1", "--seed"},
                                        {"--timeout 0", "--timeout"}, {"--timestep-index 0 --timesteps 0", "--timestep-index"}};
  for (const std::string command : {"pairwise", "groups", "predict"})
    for (const auto& bad : shared) expect_usage_error({command + " " + example + " " + bad.args, bad.option});
  // Grouping rules, and the significant rule without a null.
  for (const std::string command : {"groups", "predict"}) {
    expect_usage_error({command + " " + example + " --rule bogus", "--rule"});
    expect_usage_error({command + " " + example + " --summary bogus", "--summary"});
    expect_usage_error({command + " " + example + " --permutations 0 --tasks task_0,task_1", "--rule"});
  }
  for (const auto& bad : shared)
    expect_usage_error({"analyze " + example + " -o " + std::string(WAM_BINARY_DIR) + "/exit_codes_report " + bad.args, bad.option});
  const std::vector<BadUsage> own = {
      {"separability", "no dump file given"},
      {"separability " + example + " -o", "-o"},
      {"pairwise " + example + " --summary max", "--summary"},
      {"groups " + example + " --summary max", "--summary"},
      {"groups " + example + " --threshold -1", "--threshold"},
      {"groups " + example + " --threshold 11", "--threshold"},
      {"groups " + example + " --threshold nan", "--threshold"},
      {"predict " + example + " --threshold -1", "--threshold"},
      {"predict " + example + " --threshold inf", "--threshold"},
      {"analyze " + example + " -o x --threshold -1", "--threshold"},
      {"analyze " + example, "--output"},
  };
  for (const auto& bad : own) expect_usage_error(bad);
}

TEST_CASE("exit codes: basis and inspect refuse bad option values with exit 2", "[exit_codes]") {
  const std::vector<BadUsage> table = {
      {"basis -k 0", "-k"},                       {"basis -k 5000", "-k"},
      {"basis -k 200", "-k"},                     {"basis --oversampling -1", "--oversampling"},
      {"basis --power-iterations 101", "--power-iterations"}, {"basis --power-iterations -2", "--power-iterations"},
      {"basis --threads 0", "--threads"},         {"basis --memory 0", "--memory"},
      {"basis --memory 12X", "--memory"},         {"basis --layer-groups 5-2", "--layer-groups"},
      {"basis --layer-groups 99", "--layer-groups"}, {"basis --layer-groups 0 --layers 1", "--layer-groups"},
      {"basis --layers 99", "--layers"},          {"basis --tasks nosuch", "--tasks"},
      {"basis --seed -1", "--seed"},              {"basis --timeout 0", "--timeout"},
      {"basis --layer-groups 20-29", "--layer-groups"}, {"basis --timestep-index 0 --timesteps 0", "--timestep-index"},
      {"inspect --timeout 0", "--timeout"},       {"inspect --timeout abc", "--timeout"},
      {"inspect --deep --trusted", "--trusted"},  {"inspect --bogus", "--bogus"},
  };
  for (const auto& bad : table) {
    const auto space = bad.args.find(' ');
    expect_usage_error({bad.args.substr(0, space) + " " + example + bad.args.substr(space), bad.option});
  }
  expect_usage_error({"inspect", "--files"});
}

TEST_CASE("exit codes: dynamics and overlap refuse bad option values with exit 2", "[exit_codes]") {
  // Checked before the basis file (here the example dump, never opened as one) or the dynamics files are read.
  const std::string dynamics = "dynamics " + example + " " + example + " --perturbations camera ";
  const std::vector<BadUsage> table = {
      {dynamics + "--samples foo", "--samples"},     {dynamics + "--ridge -1", "--ridge"},
      {dynamics + "--ridge nan", "--ridge"},         {dynamics + "--ridge x", "--ridge"},
      {dynamics + "--layers 0", "--layers"},         {dynamics + "--tasks nosuch", "--tasks"},
      {dynamics + "--layers 99", "--layers"},        {dynamics + "--timestep-index 0 --timesteps 0", "--timestep-index"},
      {dynamics + "--timeout 0", "--timeout"},       {dynamics + "--bogus", "--bogus"},
      {"dynamics " + example + " " + example, "--perturbations"},  // two perturbations: a dynamics file is of one
      {"dynamics " + example, "DUMP... BASIS.h5"},
      {"overlap", "no dynamics file given"},
      {"overlap a.h5 b.h5 --top 0", "--top"},        {"overlap a.h5 b.h5 --top x", "--top"},
      {"overlap a.h5 b.h5 --sources foo", "--sources"}, {"overlap a.h5 --sources files", "--sources"},
      {"overlap a.h5 b.h5 -o ''", "-o"},             {"overlap a.h5 b.h5 --bogus", "--bogus"},
  };
  for (const auto& bad : table) expect_usage_error(bad);
}

TEST_CASE("exit codes: no command or an unknown one is a usage error, the usage on stderr", "[exit_codes]") {
  const CliResult bare = run_cli("");
  CHECK(bare.exit_code == 2);
  CHECK(bare.out.empty());
  CHECK(bare.err.find("usage: wam-separability <command>") != std::string::npos);
  const CliResult help = run_cli("--help");
  CHECK(help.exit_code == 0);
  CHECK(help.out.find("usage: wam-separability <command>") == 0);
  CHECK(help.err.empty());
  expect_usage_error({"nosuch", "unknown command 'nosuch' (see"});  // nothing close: no suggestion
  expect_usage_error({"separabilty", "unknown command 'separabilty'; did you mean 'separability'?"});
  expect_usage_error({"pairwse", "did you mean 'pairwise'?"});
}
