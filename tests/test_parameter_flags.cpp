// The CLI's side of the library's parameter errors (issue 14, cli/parameter_flags.cpp): a bad
// value of every option that the library checks is a usage error, exit 2, one line
// "wam-separability: error: <option>: <what is wrong>", naming the option and not the library's
// parameter, whichever command and layer checked it.
#include <catch2/catch.hpp>

#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "wamsep/error.hpp"

using wam::Parameter;

namespace {

const std::string example = std::string(WAM_SOURCE_DIR) + "/data/example.h5";
const std::string synth_out = std::string(WAM_BINARY_DIR) + "/parameter_flags_synth.h5";

struct BadValue {
  std::string args;    // after the executable
  std::string option;  // the option the line starts with
};

// Per parameter, the command lines that give it a bad value through its option. Parameters that no
// option sets are in kNoOption.
const std::multimap<Parameter, BadValue>& bad_values() {
  const std::string synth = "synth -o " + synth_out + " ";
  static const std::multimap<Parameter, BadValue> table = {
      {Parameter::selection_perturbations, {"separability " + example + " --perturbations nosuch", "--perturbations"}},
      {Parameter::selection_perturbations, {"basis " + example + " --perturbations nosuch", "--perturbations"}},
      {Parameter::selection_tasks, {"separability " + example + " --tasks nosuch", "--tasks"}},
      {Parameter::selection_tasks, {"pairwise " + example + " --tasks nosuch", "--tasks"}},
      {Parameter::selection_tasks, {"basis " + example + " --tasks nosuch", "--tasks"}},
      {Parameter::selection_layers, {"separability " + example + " --layers 999", "--layers"}},
      {Parameter::selection_layers, {"basis " + example + " --layers 999", "--layers"}},
      {Parameter::selection_layers, {"pairwise " + example + " --layers 20-27", "--layers"}},  // a range holding no stored layer
      {Parameter::selection_timesteps, {"separability " + example + " --timesteps 0.5", "--timesteps"}},
      {Parameter::selection_timestep_indices, {"separability " + example + " --timestep-index 3", "--timestep-index"}},
      {Parameter::selection_timestep_indices, {"basis " + example + " --timestep-index 3-5", "--timestep-index"}},
      {Parameter::metric_scaling, {"separability " + example + " --scale foo", "--scale"}},
      {Parameter::metric_scaling, {"groups " + example + " --scale foo", "--scale"}},
      {Parameter::metric_components, {"separability " + example + " --components 0", "--components"}},
      {Parameter::metric_components, {"pairwise " + example + " --components 17", "--components"}},
      {Parameter::metric_C, {"separability " + example + " -C 0", "-C"}},
      {Parameter::metric_C, {"predict " + example + " -C 1e16", "-C"}},
      {Parameter::metric_tolerance, {"separability " + example + " --svm-tolerance 0", "--svm-tolerance"}},
      {Parameter::metric_permutations, {"separability " + example + " --permutations -1", "--permutations"}},
      {Parameter::metric_cv_folds, {"separability " + example + " --cv 1", "--cv"}},
      {Parameter::metric_cv_folds, {"analyze " + example + " -o " + std::string(WAM_BINARY_DIR) + "/parameter_flags_report --cv 1", "--cv"}},
      {Parameter::pair_summary, {"pairwise " + example + " --summary max", "--summary"}},
      {Parameter::pair_summary, {"groups " + example + " --summary max", "--summary"}},
      {Parameter::pair_summary, {"predict " + example + " --summary max", "--summary"}},
      {Parameter::link_rule, {"groups " + example + " --rule bogus", "--rule"}},
      {Parameter::link_rule, {"predict " + example + " --rule bogus", "--rule"}},
      {Parameter::basis_k, {"basis " + example + " -k 0", "-k"}},
      {Parameter::basis_k, {"basis " + example + " -k 5000", "-k"}},
      {Parameter::basis_oversampling, {"basis " + example + " --oversampling -1", "--oversampling"}},
      {Parameter::basis_power_iterations, {"basis " + example + " --power-iterations 101", "--power-iterations"}},
      {Parameter::basis_threads, {"basis " + example + " --threads 0", "--threads"}},
      {Parameter::basis_memory_bytes, {"basis " + example + " --memory 0", "--memory"}},  // refused by its parser first
      {Parameter::metric_memory_bytes, {"separability " + example + " --memory 1K", "--memory"}},
      {Parameter::metric_memory_bytes, {"pairwise " + example + " --memory 64K", "--memory"}},
      {Parameter::basis_layer_groups, {"basis " + example + " --layer-groups 99", "--layer-groups"}},
      {Parameter::basis_layer_groups, {"basis " + example + " --layer-groups 0-1,999", "--layer-groups"}},
      {Parameter::synth_model, {synth + "--model ''", "--model"}},
      {Parameter::synth_module, {synth + "--module ''", "--module"}},
      {Parameter::synth_perturbations, {synth + "--perturbations a/b", "--perturbations"}},
      {Parameter::synth_tasks, {synth + "--n-tasks 0", "--n-tasks"}},
      {Parameter::synth_layers, {synth + "--n-layers 0", "--n-layers"}},
      {Parameter::synth_timesteps, {synth + "--n-timesteps 0", "--n-timesteps"}},
      {Parameter::synth_pairs, {synth + "--pairs 0", "--pairs"}},
      {Parameter::synth_dim, {synth + "--dim 10", "--dim"}},
      {Parameter::synth_rows, {synth + "--rows -1", "--rows"}},
      {Parameter::synth_groups, {synth + "--groups 0,0", "--groups"}},
      {Parameter::synth_strength, {synth + "--strength -1", "--strength"}},
      {Parameter::synth_dtype, {synth + "--dtype int8", "--dtype"}},
      // synth checks its spec before the writer sees the dtype; the option is the same.
      {Parameter::dump_dtype, {synth + "--dtype float8", "--dtype"}},
      // lqr checks its schedule before it opens a file.
      {Parameter::lqr_r_init, {"lqr basis.h5 dynamics.h5 --r-init 0", "--r-init"}},
      {Parameter::lqr_r_final, {"lqr basis.h5 dynamics.h5 --r-init 2 --r-final 1", "--r-final"}},
      {Parameter::lqr_tau_r, {"lqr basis.h5 dynamics.h5 --tau-r -1", "--tau-r"}},
      {Parameter::lqr_chunks, {"lqr basis.h5 dynamics.h5 --chunks 0", "--chunks"}},
      {Parameter::lqr_q, {"lqr basis.h5 dynamics.h5 --q -1", "--q"}},
      {Parameter::lqr_q_feature, {"lqr basis.h5 dynamics.h5 --q-feature nan", "--q-feature"}},
      {Parameter::lqr_q_terminal, {"lqr basis.h5 dynamics.h5 --q-terminal 1e13", "--q-terminal"}},
      {Parameter::lqr_lambda, {"lqr basis.h5 dynamics.h5 --lambda -1e13", "--lambda"}},
      {Parameter::lqr_setpoint, {"lqr basis.h5 dynamics.h5 --setpoint relative", "--setpoint"}},
      {Parameter::lqr_control, {"lqr basis.h5 dynamics.h5 --control full", "--control"}},
  };
  return table;
}

// SvmOptions::max_iterations: the CLI always uses the library's default.
const std::set<Parameter> kNoOption = {Parameter::metric_max_iterations};

}  // namespace

TEST_CASE("parameter flags: a bad value of every option the library checks exits 2 naming the option", "[parameter_flags]") {
  const auto& table = bad_values();
  for (const Parameter parameter : wam::kParameters) {
    INFO("parameter " << wam::parameter_name(parameter));
    CHECK((table.count(parameter) > 0) != (kNoOption.count(parameter) > 0));  // every parameter is covered
  }
  std::filesystem::remove(synth_out);
  for (const auto& [parameter, bad] : table) {
    const CliResult result = run_cli(bad.args, "timeout -s KILL 60 ");
    INFO(wam::parameter_name(parameter) << ": " << bad.args << "\nexit " << result.exit_code << ", stderr: " << result.err);
    CHECK(result.exit_code == 2);
    CHECK(count_lines(result.err) == 1);
    CHECK(result.err.rfind("wam-separability: error: " + bad.option + ": ", 0) == 0);
    CHECK(result.err.find("::") == std::string::npos);  // the option, not the library's name for it
    CHECK(result.out.empty());
    CHECK(!std::filesystem::exists(synth_out));
  }
}

TEST_CASE("parameter flags: the library's input errors get the option as context where the CLI has one", "[parameter_flags]") {
  const std::string dir = fresh_test_dir("parameter_flags_outcomes");
  // Two outcomes: too few for a correlation, an input error (exit 1) of --outcomes.
  {
    std::ofstream(dir + "/cases.csv") << "model,perturbation,source_task,target_task,hinge_loss\n"
                                         "m,camera,a,a,0.1\nm,camera,a,b,0.2\n";
    std::ofstream(dir + "/outcomes.csv") << "model,perturbation,source_task,target_task,success_unsteered,success_steered\n"
                                            "m,camera,a,a,0.1,0.5\nm,camera,a,b,0.2,0.3\n";
  }
  const CliResult result = run_cli("predict --cases " + dir + "/cases.csv --outcomes " + dir + "/outcomes.csv");
  INFO(result.err);
  CHECK(result.exit_code == 1);
  CHECK(result.err == "wam-separability: error: --outcomes: 2 matched (hinge loss, steering gain) pairs; at least 3 are "
                      "needed for a correlation and a leave-one-out error\n");
}
