#pragma once
// The one list of the library's checked parameters (wam::Parameter, wamsep/error.hpp), with what
// each front end calls it. Everything that enumerates them is generated from it (wamsep/error.hpp):
// the enum, kParameters and kParameterSpellings, which parameter_name, the CLI's parameter_flag and
// the Python binding's keyword read. X(enumerator, name in the library's API, CLI option or
// nullptr, Python keyword or nullptr): nullptr where that front end sets no such value (the CLI
// always uses the library's default; the binding names the parameter as the library does).
#define WAM_PARAMETERS(X)                                                                                    \
  /* SweepSelection (wamsep/metric_sweep.hpp), checked against the dumps by select_task_groups. */        \
  X(selection_perturbations, "SweepSelection::perturbations", "--perturbations", "perturbations")            \
  X(selection_tasks, "SweepSelection::tasks", "--tasks", "tasks")                                            \
  X(selection_layers, "SweepSelection::layers", "--layers", "layers")                                        \
  X(selection_timesteps, "SweepSelection::timesteps", "--timesteps", "timesteps")                            \
  X(selection_timestep_indices, "SweepSelection::timestep_indices", "--timestep-index", nullptr)             \
  /* MetricOptions (wamsep/separability_metric.hpp): check_metric_options, parse_point_scaling. */         \
  X(metric_scaling, "MetricOptions::scaling", "--scale", "scale")                                            \
  X(metric_components, "MetricOptions::pca.k", "--components", "components")                                 \
  X(metric_C, "MetricOptions::svm.C", "-C", "C")                                                             \
  X(metric_tolerance, "MetricOptions::svm.tolerance", "--svm-tolerance", "svm_tolerance")                    \
  X(metric_max_iterations, "MetricOptions::svm.max_iterations", nullptr, "max_iterations")                   \
  X(metric_permutations, "MetricOptions::chance.permutations", "--permutations", "permutations")             \
  X(metric_cv_folds, "MetricOptions::chance.cv_folds", "--cv", "cv")                                         \
  X(metric_memory_bytes, "MetricOptions::memory_bytes", "--memory", "memory")                                \
  /* The pair summary and the grouping rule (wamsep/pairwise.hpp, wamsep/task_grouping.hpp). */             \
  X(pair_summary, "PairSummary", "--summary", "summary")                                                     \
  X(link_rule, "LinkRule", "--rule", "rule")                                                                 \
  /* BasisOptions and the layer groups of plan_basis_jobs (wamsep/subspace_basis.hpp). */                  \
  X(basis_k, "BasisOptions::svd.k", "-k", "k")                                                               \
  X(basis_oversampling, "BasisOptions::svd.oversampling", "--oversampling", "oversampling")                  \
  X(basis_power_iterations, "BasisOptions::svd.power_iterations", "--power-iterations", "power_iterations")   \
  X(basis_threads, "BasisOptions::svd.threads", "--threads", "threads")                                      \
  X(basis_memory_bytes, "BasisOptions::memory_bytes", "--memory", "memory")                                  \
  X(basis_layer_groups, "layer_groups", "--layer-groups", "layer_groups")                                    \
  /* SyntheticDumpSpec (the synthetic dump writer): check_synthetic_spec, parse_groups. */                 \
  X(synth_model, "SyntheticDumpSpec::model", "--model", nullptr)                                             \
  X(synth_module, "SyntheticDumpSpec::module", "--module", nullptr)                                          \
  X(synth_perturbations, "SyntheticDumpSpec::perturbations", "--perturbations", nullptr)                     \
  X(synth_tasks, "SyntheticDumpSpec::tasks", "--n-tasks", nullptr)                                           \
  X(synth_layers, "SyntheticDumpSpec::layers", "--n-layers", nullptr)                                        \
  X(synth_timesteps, "SyntheticDumpSpec::timesteps", "--n-timesteps", nullptr)                               \
  X(synth_pairs, "SyntheticDumpSpec::pairs", "--pairs", nullptr)                                             \
  X(synth_dim, "SyntheticDumpSpec::dim", "--dim", nullptr)                                                   \
  X(synth_rows, "SyntheticDumpSpec::rows", "--rows", nullptr)                                                \
  X(synth_groups, "SyntheticDumpSpec::groups", "--groups", nullptr)                                          \
  X(synth_strength, "SyntheticDumpSpec::strength", "--strength", nullptr)                                    \
  X(synth_dtype, "SyntheticDumpSpec::dtype", "--dtype", nullptr)                                             \
  /* DumpWriterOptions (the dump writer). */                                                               \
  X(dump_dtype, "DumpWriterOptions::dtype", "--dtype", nullptr)                                              \
  /* ControlPenaltySchedule (wamsep/wa_lqr.hpp): check_penalty_schedule. */                                \
  X(lqr_r_init, "ControlPenaltySchedule::r_init", "--r-init", nullptr)                                       \
  X(lqr_r_final, "ControlPenaltySchedule::r_final", "--r-final", nullptr)                                    \
  X(lqr_tau_r, "ControlPenaltySchedule::tau_r", "--tau-r", nullptr)                                          \
  X(lqr_chunks, "ControlPenaltySchedule::chunks", "--chunks", nullptr)                                       \
  /* WaLqrOptions (analysis/wa_lqr_gains.hpp): check_wa_lqr_options, parse_setpoint, parse_control_map. */    \
  X(lqr_q, "WaLqrOptions::q", "--q", nullptr)                                                                 \
  X(lqr_q_feature, "WaLqrOptions::q_feature", "--q-feature", nullptr)                                         \
  X(lqr_q_terminal, "WaLqrOptions::q_terminal", "--q-terminal", nullptr)                                      \
  X(lqr_lambda, "WaLqrOptions::lambda", "--lambda", nullptr)                                                  \
  X(lqr_setpoint, "WaLqrOptions::setpoint", "--setpoint", nullptr)                                            \
  X(lqr_control, "WaLqrOptions::control", "--control", nullptr)
