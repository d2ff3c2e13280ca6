#pragma once
// The one list of the library's checked parameters (wam::Parameter, wamsep/error.hpp): the enum,
// kParameters and parameter_name are generated from it. X(enumerator, name in the library's API).
// The front ends spell them their own way, each in an exhaustive switch over Parameter that the
// build refuses when an enumerator is missing (-Werror=switch): the CLI's option in
// cli/parameter_flags.cpp, the binding's keyword in python/options.cpp.
#define WAM_PARAMETERS(X)                                                                                   \
  /* SweepSelection (wamsep/metric_sweep.hpp), checked against the dumps by select_task_groups. */          \
  X(selection_perturbations, "SweepSelection::perturbations")                                               \
  X(selection_tasks, "SweepSelection::tasks")                                                               \
  X(selection_layers, "SweepSelection::layers")                                                             \
  X(selection_timesteps, "SweepSelection::timesteps")                                                       \
  X(selection_timestep_indices, "SweepSelection::timestep_indices")                                         \
  /* MetricOptions (wamsep/separability_metric.hpp): check_metric_options, parse_point_scaling. */          \
  X(metric_scaling, "MetricOptions::scaling")                                                               \
  X(metric_components, "MetricOptions::pca.k")                                                              \
  X(metric_C, "MetricOptions::svm.C")                                                                       \
  X(metric_tolerance, "MetricOptions::svm.tolerance")                                                       \
  X(metric_max_iterations, "MetricOptions::svm.max_iterations")                                             \
  X(metric_permutations, "MetricOptions::chance.permutations")                                              \
  X(metric_cv_folds, "MetricOptions::chance.cv_folds")                                                      \
  X(metric_memory_bytes, "MetricOptions::memory_bytes")                                                     \
  /* The pair summary and the grouping rule (wamsep/pairwise.hpp, wamsep/task_grouping.hpp). */             \
  X(pair_summary, "PairSummary")                                                                            \
  X(link_rule, "LinkRule")                                                                                  \
  /* BasisOptions and the layer groups of plan_basis_jobs (wamsep/subspace_basis.hpp). */                   \
  X(basis_k, "BasisOptions::svd.k")                                                                         \
  X(basis_oversampling, "BasisOptions::svd.oversampling")                                                   \
  X(basis_power_iterations, "BasisOptions::svd.power_iterations")                                           \
  X(basis_threads, "BasisOptions::svd.threads")                                                             \
  X(basis_memory_bytes, "BasisOptions::memory_bytes")                                                       \
  X(basis_layer_groups, "layer_groups")                                                                     \
  /* SyntheticDumpSpec (the synthetic dump writer): check_synthetic_spec, parse_groups. */                  \
  X(synth_model, "SyntheticDumpSpec::model")                                                                \
  X(synth_module, "SyntheticDumpSpec::module")                                                              \
  X(synth_perturbations, "SyntheticDumpSpec::perturbations")                                                \
  X(synth_tasks, "SyntheticDumpSpec::tasks")                                                                \
  X(synth_layers, "SyntheticDumpSpec::layers")                                                              \
  X(synth_timesteps, "SyntheticDumpSpec::timesteps")                                                        \
  X(synth_pairs, "SyntheticDumpSpec::pairs")                                                                \
  X(synth_dim, "SyntheticDumpSpec::dim")                                                                    \
  X(synth_rows, "SyntheticDumpSpec::rows")                                                                  \
  X(synth_groups, "SyntheticDumpSpec::groups")                                                              \
  X(synth_strength, "SyntheticDumpSpec::strength")                                                          \
  X(synth_dtype, "SyntheticDumpSpec::dtype")                                                                \
  /* DumpWriterOptions (the dump writer). */                                                                \
  X(dump_dtype, "DumpWriterOptions::dtype")                                                                 \
  /* ControlPenaltySchedule (wamsep/wa_lqr.hpp): check_penalty_schedule. */                                 \
  X(lqr_r_init, "ControlPenaltySchedule::r_init")                                                           \
  X(lqr_r_final, "ControlPenaltySchedule::r_final")                                                         \
  X(lqr_tau_r, "ControlPenaltySchedule::tau_r")                                                             \
  X(lqr_chunks, "ControlPenaltySchedule::chunks")                                                           \
  /* WaLqrOptions (analysis/wa_lqr_gains.hpp): check_wa_lqr_options, parse_setpoint, parse_control_map. */  \
  X(lqr_q, "WaLqrOptions::q")                                                                               \
  X(lqr_q_feature, "WaLqrOptions::q_feature")                                                               \
  X(lqr_q_terminal, "WaLqrOptions::q_terminal")                                                             \
  X(lqr_lambda, "WaLqrOptions::lambda")                                                                     \
  X(lqr_setpoint, "WaLqrOptions::setpoint")                                                                 \
  X(lqr_control, "WaLqrOptions::control")
