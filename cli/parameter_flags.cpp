#include "cli/parameter_flags.hpp"

namespace wam::cli {

const char* parameter_flag(Parameter parameter) {
  switch (parameter) {
    case Parameter::selection_perturbations: return "--perturbations";
    case Parameter::selection_tasks: return "--tasks";
    case Parameter::selection_layers: return "--layers";
    case Parameter::selection_timesteps: return "--timesteps";
    case Parameter::selection_timestep_indices: return "--timestep-index";
    case Parameter::metric_scaling: return "--scale";
    case Parameter::metric_components: return "--components";
    case Parameter::metric_C: return "-C";
    case Parameter::metric_tolerance: return "--svm-tolerance";
    case Parameter::metric_max_iterations: return nullptr;
    case Parameter::metric_permutations: return "--permutations";
    case Parameter::metric_cv_folds: return "--cv";
    case Parameter::metric_memory_bytes: return "--memory";
    case Parameter::pair_summary: return "--summary";
    case Parameter::link_rule: return "--rule";
    case Parameter::basis_k: return "-k";
    case Parameter::basis_oversampling: return "--oversampling";
    case Parameter::basis_power_iterations: return "--power-iterations";
    case Parameter::basis_threads: return "--threads";
    case Parameter::basis_memory_bytes: return "--memory";
    case Parameter::basis_layer_groups: return "--layer-groups";
    case Parameter::synth_model: return "--model";
    case Parameter::synth_module: return "--module";
    case Parameter::synth_perturbations: return "--perturbations";
    case Parameter::synth_tasks: return "--n-tasks";
    case Parameter::synth_layers: return "--n-layers";
    case Parameter::synth_timesteps: return "--n-timesteps";
    case Parameter::synth_pairs: return "--pairs";
    case Parameter::synth_dim: return "--dim";
    case Parameter::synth_rows: return "--rows";
    case Parameter::synth_groups: return "--groups";
    case Parameter::synth_strength: return "--strength";
    case Parameter::synth_dtype: return "--dtype";
    case Parameter::dump_dtype: return "--dtype";
    case Parameter::lqr_r_init: return "--r-init";
    case Parameter::lqr_r_final: return "--r-final";
    case Parameter::lqr_tau_r: return "--tau-r";
    case Parameter::lqr_chunks: return "--chunks";
    case Parameter::lqr_q: return "--q";
    case Parameter::lqr_q_feature: return "--q-feature";
    case Parameter::lqr_q_terminal: return "--q-terminal";
    case Parameter::lqr_lambda: return "--lambda";
    case Parameter::lqr_setpoint: return "--setpoint";
    case Parameter::lqr_control: return "--control";
  }
  return nullptr;
}

std::string usage_message(const ParameterError& error) {
  const char* flag = parameter_flag(error.parameter());
  return flag != nullptr ? std::string(flag) + ": " + error.detail() : std::string(error.what());
}

}  // namespace wam::cli
