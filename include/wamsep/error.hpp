#pragma once
#include <cstddef>
#include <stdexcept>
#include <string>

namespace wam {

// A problem with the user's input or environment: the message is one line naming the file,
// the object and what was expected. The CLI prints it and exits non-zero. Names in the message
// may come from a file: they are escaped (io::printable), so the line stays one line. The
// message is in the library's terms (no CLI option): a caller may add its own as context.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message);  // io/error.cpp
  explicit InputError(const char* message) : InputError(std::string(message)) {}
};

// Every parameter of the library that a caller can give a bad value (liblinear's
// check_parameter): a field of an options struct, or what a parse_* function reads. The CLI maps
// each to its option (cli/parameter_flags.cpp); a binding to its keyword argument.
enum class Parameter {
  // SweepSelection (analysis/metric_sweep.hpp), checked against the dumps by select_task_groups.
  selection_perturbations,
  selection_tasks,
  selection_layers,
  selection_timesteps,
  selection_timestep_indices,
  // MetricOptions (analysis/separability_metric.hpp): check_metric_options, parse_point_scaling.
  metric_scaling,
  metric_components,
  metric_C,
  metric_tolerance,
  metric_max_iterations,
  metric_permutations,
  metric_cv_folds,
  metric_memory_bytes,
  // The pair summary and the grouping rule (analysis/pairwise.hpp, analysis/task_grouping.hpp).
  pair_summary,
  link_rule,
  // BasisOptions and the layer groups of plan_basis_jobs (analysis/subspace_basis.hpp).
  basis_k,
  basis_oversampling,
  basis_power_iterations,
  basis_threads,
  basis_memory_bytes,
  basis_layer_groups,
  // SyntheticDumpSpec (analysis/synthetic_dump.hpp): check_synthetic_spec, parse_groups.
  synth_model,
  synth_module,
  synth_perturbations,
  synth_tasks,
  synth_layers,
  synth_timesteps,
  synth_pairs,
  synth_dim,
  synth_rows,
  synth_groups,
  synth_strength,
  synth_dtype,
  // DumpWriterOptions (io/dump_writer.hpp).
  dump_dtype,
  // ControlPenaltySchedule (wamsep/wa_lqr.hpp): check_penalty_schedule.
  lqr_r_init,
  lqr_r_final,
  lqr_tau_r,
  lqr_chunks,
  // WaLqrOptions (analysis/wa_lqr_gains.hpp): check_wa_lqr_options, parse_setpoint, parse_control_map.
  lqr_q,
  lqr_q_feature,
  lqr_q_terminal,
  lqr_lambda,
  lqr_setpoint,
  lqr_control,
};

// Every enumerator of Parameter, in declaration order.
inline constexpr Parameter kParameters[] = {
    Parameter::selection_perturbations,      Parameter::selection_tasks,              Parameter::selection_layers,
    Parameter::selection_timesteps,          Parameter::selection_timestep_indices,   Parameter::metric_scaling,
    Parameter::metric_components,            Parameter::metric_C,                     Parameter::metric_tolerance,
    Parameter::metric_max_iterations,        Parameter::metric_permutations,          Parameter::metric_cv_folds,
    Parameter::metric_memory_bytes,
    Parameter::pair_summary,                 Parameter::link_rule,                    Parameter::basis_k,
    Parameter::basis_oversampling,           Parameter::basis_power_iterations,       Parameter::basis_threads,
    Parameter::basis_memory_bytes,           Parameter::basis_layer_groups,           Parameter::synth_model,
    Parameter::synth_module,                 Parameter::synth_perturbations,          Parameter::synth_tasks,
    Parameter::synth_layers,                 Parameter::synth_timesteps,              Parameter::synth_pairs,
    Parameter::synth_dim,                    Parameter::synth_rows,                   Parameter::synth_groups,
    Parameter::synth_strength,               Parameter::synth_dtype,                  Parameter::dump_dtype,
    Parameter::lqr_r_init,                   Parameter::lqr_r_final,                  Parameter::lqr_tau_r,
    Parameter::lqr_chunks,                   Parameter::lqr_q,                        Parameter::lqr_q_feature,
    Parameter::lqr_q_terminal,               Parameter::lqr_lambda,                   Parameter::lqr_setpoint,
    Parameter::lqr_control,
};

// The parameter as the library's API spells it: "SweepSelection::tasks", "MetricOptions::svm.C".
// nullptr for a value that is no enumerator.
inline const char* parameter_name(Parameter parameter) {
  switch (parameter) {
    case Parameter::selection_perturbations: return "SweepSelection::perturbations";
    case Parameter::selection_tasks: return "SweepSelection::tasks";
    case Parameter::selection_layers: return "SweepSelection::layers";
    case Parameter::selection_timesteps: return "SweepSelection::timesteps";
    case Parameter::selection_timestep_indices: return "SweepSelection::timestep_indices";
    case Parameter::metric_scaling: return "MetricOptions::scaling";
    case Parameter::metric_components: return "MetricOptions::pca.k";
    case Parameter::metric_C: return "MetricOptions::svm.C";
    case Parameter::metric_tolerance: return "MetricOptions::svm.tolerance";
    case Parameter::metric_max_iterations: return "MetricOptions::svm.max_iterations";
    case Parameter::metric_permutations: return "MetricOptions::chance.permutations";
    case Parameter::metric_cv_folds: return "MetricOptions::chance.cv_folds";
    case Parameter::metric_memory_bytes: return "MetricOptions::memory_bytes";
    case Parameter::pair_summary: return "PairSummary";
    case Parameter::link_rule: return "LinkRule";
    case Parameter::basis_k: return "BasisOptions::svd.k";
    case Parameter::basis_oversampling: return "BasisOptions::svd.oversampling";
    case Parameter::basis_power_iterations: return "BasisOptions::svd.power_iterations";
    case Parameter::basis_threads: return "BasisOptions::svd.threads";
    case Parameter::basis_memory_bytes: return "BasisOptions::memory_bytes";
    case Parameter::basis_layer_groups: return "layer_groups";
    case Parameter::synth_model: return "SyntheticDumpSpec::model";
    case Parameter::synth_module: return "SyntheticDumpSpec::module";
    case Parameter::synth_perturbations: return "SyntheticDumpSpec::perturbations";
    case Parameter::synth_tasks: return "SyntheticDumpSpec::tasks";
    case Parameter::synth_layers: return "SyntheticDumpSpec::layers";
    case Parameter::synth_timesteps: return "SyntheticDumpSpec::timesteps";
    case Parameter::synth_pairs: return "SyntheticDumpSpec::pairs";
    case Parameter::synth_dim: return "SyntheticDumpSpec::dim";
    case Parameter::synth_rows: return "SyntheticDumpSpec::rows";
    case Parameter::synth_groups: return "SyntheticDumpSpec::groups";
    case Parameter::synth_strength: return "SyntheticDumpSpec::strength";
    case Parameter::synth_dtype: return "SyntheticDumpSpec::dtype";
    case Parameter::dump_dtype: return "DumpWriterOptions::dtype";
    case Parameter::lqr_r_init: return "ControlPenaltySchedule::r_init";
    case Parameter::lqr_r_final: return "ControlPenaltySchedule::r_final";
    case Parameter::lqr_tau_r: return "ControlPenaltySchedule::tau_r";
    case Parameter::lqr_chunks: return "ControlPenaltySchedule::chunks";
    case Parameter::lqr_q: return "WaLqrOptions::q";
    case Parameter::lqr_q_feature: return "WaLqrOptions::q_feature";
    case Parameter::lqr_q_terminal: return "WaLqrOptions::q_terminal";
    case Parameter::lqr_lambda: return "WaLqrOptions::lambda";
    case Parameter::lqr_setpoint: return "WaLqrOptions::setpoint";
    case Parameter::lqr_control: return "WaLqrOptions::control";
  }
  return nullptr;
}

// A bad parameter value, unusable on its own (scaling "foo", tasks 0) or for the dumps given
// (a task or layer they do not hold). what() is one line, "<parameter_name>: <detail>", in the
// library's terms; detail() is what is wrong and what is expected, for a caller that names the
// parameter its own way (the CLI: "--tasks: <detail>", exit 2). Names in it are escaped as in
// InputError.
class ParameterError : public std::invalid_argument {
 public:
  ParameterError(Parameter parameter, const std::string& detail);  // io/error.cpp

  Parameter parameter() const noexcept { return parameter_; }
  const char* detail() const noexcept { return what() + detail_offset_; }

 private:
  static const char* name_of(Parameter parameter) {
    const char* name = parameter_name(parameter);
    return name != nullptr ? name : "?";
  }
  Parameter parameter_;
  std::size_t detail_offset_;
};

}  // namespace wam
