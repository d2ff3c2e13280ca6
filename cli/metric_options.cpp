#include "cli/metric_options.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <thread>

#include "analysis/sweep_warnings.hpp"
#include "cli/option_lists.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

void MetricCliOptions::add_to(po::options_description& options) {
  options.add_options()("files", po::value(&files), "dump files (.h5)")(
      "perturbation", po::value(&perturbations), "perturbations to analyse, comma-separated (default: all)")(
      "tasks", po::value(&tasks), "tasks to analyse, comma-separated names (default: all)")(
      "layers", po::value(&layers), "layer indices, e.g. 0-9,27 (default: all stored)")(
      "timesteps", po::value(&timesteps), "timestep values, comma-separated (default: all stored)")(
      "C,C", po::value(&C)->default_value(C), "SVM regularisation constant C")(
      "center", po::bool_switch(&center), "textbook PCA: subtract the mean contrastive direction first")(
      "scale", po::value(&scale)->default_value(scale), "scaling of the projected points: rms, standardize or none")(
      "components", po::value(&components)->default_value(components), "number of principal directions k")(
      "svm-tolerance", po::value(&svm_tolerance)->default_value(svm_tolerance), "relative duality gap at which the SVM stops")(
      "seed", seed_value(seed, "--seed"), "random seed of the permutations and the CV folds (the PCA and SVM are exact)")(
      "permutations", po::value(&permutations)->default_value(permutations),
      "relabelled copies per row for the chance level and p-values (0: none; README.md, \"Chance level\")")(
      "cv", po::value(&cv_folds)->default_value(cv_folds), "F-fold held-out loss over pairs (0: none; 5 is a good choice; a set with fewer than F pairs uses one fold per pair)")(
      "alpha", po::value(&alpha)->default_value(alpha), "significance level of beats_chance and of the steerable / group decisions")(
      "save-null", po::bool_switch(&save_null), "also write every permutation's labels and the CV folds into OUT.h5")(
      "drop-nonfinite", po::bool_switch(&drop_non_finite),
      "leave out every sample holding a NaN or Inf (and its pairs) instead of stopping; the count is printed and recorded")(
      "threads", po::value(&threads)->default_value(threads), "worker threads, default all cores (results identical for any value)");
  containment.add_to(options);
}

analysis::SweepSelection MetricCliOptions::selection() const {
  analysis::SweepSelection selection;
  selection.perturbations = parse_name_list(perturbations);
  selection.tasks = parse_name_list(tasks);
  selection.layers = parse_index_list(layers, "--layers");
  selection.timesteps = parse_number_list(timesteps, "--timesteps");
  return selection;
}

int MetricCliOptions::default_threads() { return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 256u)); }

std::vector<analysis::TaskGroup> MetricCliOptions::task_groups(const io::DumpSet& dumps) {
  auto groups = analysis::select_task_groups(dumps, selection());
  for (const auto& file : dumps.files())
    if (file.dim < components)
      fmt::print(stderr, "wam-separability: warning: {}: D = {} is less than --components {}; its rows use {} principal direction{} (column 'components')\n",
                 file.path, file.dim, components, file.dim, file.dim == 1 ? "" : "s");
  if (drop_non_finite) {
    try {
      dropped_samples = analysis::drop_non_finite_samples(dumps, groups);
    } catch (const InputError& error) {
      throw InputError(fmt::format("--drop-nonfinite: {}", error.what()));
    }
    fmt::print(stderr, "wam-separability: --drop-nonfinite: dropped {} sample{} holding non-finite values\n", dropped_samples,
               dropped_samples == 1 ? "" : "s");
  }
  return groups;
}

analysis::MetricOptions MetricCliOptions::metric() const {
  if (files.empty()) throw UsageError("no dump file given; expected one or more .h5 activation dumps");
  analysis::MetricOptions options;
  options.chance.permutations = permutations;
  options.chance.cv_folds = cv_folds;
  options.chance.seed = seed;
  options.chance.keep_null_labels = save_null;
  options.svm.C = C;
  options.svm.tolerance = svm_tolerance;
  options.pca.k = components;
  options.pca.center = center;
  options.scaling = analysis::parse_point_scaling(scale);
  analysis::check_metric_options(options);  // ParameterError: -C, --components, --svm-tolerance, --permutations, --cv
  if (threads < 1 || threads > 256) throw UsageError(fmt::format("--threads: expected 1 to 256, got {}", threads));
  if (!(alpha > 0) || !(alpha < 1)) throw UsageError(fmt::format("--alpha: expected a number in (0, 1), got {}", alpha));
  containment.check();
  return options;
}

void MetricCliOptions::note_warnings(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                     const std::vector<analysis::TaskSet>& sets, const analysis::SweepResults& results) {
  warnings = analysis::sweep_warnings(dumps, groups, sets, results, components);
  for (const auto& w : warnings) fmt::print(stderr, "wam-separability: warning: {}\n", w);
}

io::DumpSet MetricCliOptions::open_dumps() const { return cli::open_dumps(files, containment); }

io::Metadata MetricCliOptions::metadata(const std::string& command) const {
  return {{"tool", "wam-separability 0.1.0"},
          {"command", command},
          {"files", fmt::format("{}", fmt::join(files, ","))},
          {"perturbation", perturbations.empty() ? "all" : perturbations},
          {"tasks", tasks.empty() ? "all" : tasks},
          {"layers", layers.empty() ? "all" : layers},
          {"timesteps", timesteps.empty() ? "all" : timesteps},
          {"C", io::format_number(C)},
          {"center", center ? "true" : "false"},
          {"scale", scale},
          {"components", std::to_string(components)},
          {"svm_method", "conjugate-gradient descent on a smoothed hinge with continuation, exact KKT polish, certified by the duality gap"},
          {"svm_tolerance", io::format_number(svm_tolerance)},
          {"pairing", "explicit pairs if present; by index if N+ = N-; else cyclic (k mod N+, k mod N-)"},
          {"seed", std::to_string(seed)},
          {"permutations", std::to_string(permutations)},
          {"null", permutations > 0 ? "sign-flip of d_k within pairs where every sample is in at most one pair, else label "
                                      "permutation within each task (column 'null'); p = (1 + #{null <= observed}) / (K + 1)"
                                    : "none"},
          {"cv_folds", std::to_string(cv_folds)},
          {"alpha", io::format_number(alpha)},
          {"drop_nonfinite", drop_non_finite ? fmt::format("true ({} sample{} dropped)", dropped_samples, dropped_samples == 1 ? "" : "s")
                                             : "false"},
          {"warnings", warnings.empty() ? "none" : fmt::format("{}", fmt::join(warnings, " | "))}};
}

}  // namespace wam::cli
