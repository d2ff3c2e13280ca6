#include "cli/option_groups.hpp"

#include <cstdlib>

#include "cli/rank_output.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <thread>
#include <unistd.h>

#include "cli/option_lists.hpp"

namespace wam::cli {

void InputOptions::add_files_to(po::options_description& options, bool required) {
  auto* value = po::value(&files);
  if (required) value->required();
  options.add_options()("files", value, "dump files (.h5)");
}

io::DumpSet InputOptions::open_dumps() const { return cli::open_dumps(files, containment); }

void InputOptions::add_metadata(io::Metadata& metadata) const {
  metadata.emplace_back("files", files);
}

void SelectionOptions::add_to(po::options_description& options, const char* layers_help) {
  const auto noted = [this](std::string* target, const char* option) {
    return po::value(target)->notifier([this, option](const std::string&) { given.emplace_back(option); });
  };
  options.add_options()("perturbations", noted(&perturbations, "--perturbations"), "perturbations to analyse, comma-separated names (default: all)")(
      "tasks", noted(&tasks, "--tasks"), "tasks to analyse, comma-separated names (default: all)")(
      "layers", noted(&layers, "--layers"), layers_help)(
      "timesteps", noted(&timesteps, "--timesteps"),
      "timestep values, comma-separated, each matching a stored one within a relative 1e-6 (default: all stored)")(
      "timestep-index", noted(&timestep_index, "--timestep-index"),
      "timesteps by position in /timesteps (0: the first stored) instead of value, e.g. 0,2 or 0-2; a range selects the "
      "stored positions inside it");
}

analysis::SweepSelection SelectionOptions::selection() const {
  if (!timesteps.empty() && !timestep_index.empty())
    throw UsageError("--timestep-index: give either --timesteps (values) or --timestep-index (positions), not both");
  analysis::SweepSelection selection;
  selection.perturbations = parse_name_list(perturbations);
  selection.tasks = parse_name_list(tasks);
  selection.layers = parse_index_ranges(layers, "--layers");
  selection.timesteps = parse_number_list(timesteps, "--timesteps");
  selection.timestep_indices = parse_index_ranges(timestep_index, "--timestep-index");
  const std::pair<const char*, bool> lists[] = {{"--perturbations", selection.perturbations.empty()},
                                                {"--tasks", selection.tasks.empty()},
                                                {"--layers", selection.layers.empty()},
                                                {"--timesteps", selection.timesteps.empty()},
                                                {"--timestep-index", selection.timestep_indices.empty()}};
  for (const auto& [option, empty] : lists)
    if (empty && std::find(given.begin(), given.end(), option) != given.end())
      throw UsageError(fmt::format("{}: the list selects nothing; expected one or more comma-separated items (leave the option out "
                                   "for all)", option));
  return selection;
}

namespace {

// "all" for an option not given, else the list it selects.
template <typename T>
io::Value all_or(const std::vector<T>& list) {
  if (list.empty()) return std::string("all");
  return list;
}

// One list when every model has the same (models in dump order), else "m1: a,b; m2: c".
template <typename T>
io::Value per_model_value(const std::vector<std::pair<std::string, std::vector<T>>>& lists) {
  std::vector<std::pair<std::string, std::vector<T>>> unique;
  for (const auto& item : lists)
    if (std::find_if(unique.begin(), unique.end(), [&](const auto& u) { return u.first == item.first; }) == unique.end())
      unique.push_back(item);
  if (unique.empty()) return std::vector<T>{};
  const bool same = std::all_of(unique.begin(), unique.end(), [&](const auto& u) { return u.second == unique.front().second; });
  if (same) return unique.front().second;
  std::vector<std::string> parts;
  for (const auto& [model, list] : unique) parts.push_back(fmt::format("{}: {}", model, io::value_text(io::Value(list))));
  return fmt::format("{}", fmt::join(parts, "; "));
}

}  // namespace

SelectedAxes SelectionOptions::selected_axes(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups) {
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> layers;
  std::vector<std::pair<std::string, std::vector<double>>> timesteps;
  for (const auto& group : groups) {
    if (group.entries.empty()) continue;
    const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
    std::vector<std::int64_t> layer_values;
    std::vector<double> timestep_values;
    for (int p : group.layer_positions) layer_values.push_back(file.layers.at(static_cast<std::size_t>(p)));
    for (int p : group.timestep_positions) timestep_values.push_back(file.timesteps.at(static_cast<std::size_t>(p)));
    layers.emplace_back(group.model, std::move(layer_values));
    timesteps.emplace_back(group.model, std::move(timestep_values));
  }
  return {per_model_value(layers), per_model_value(timesteps)};
}

void SelectionOptions::add_metadata(io::Metadata& metadata, const SelectedAxes& selected) const {
  const auto chosen = selection();
  metadata.emplace_back("perturbations", all_or(chosen.perturbations));
  metadata.emplace_back("tasks", all_or(chosen.tasks));
  metadata.emplace_back("layers", layers.empty() ? std::string("all") : layers);  // as given: ranges select inside them
  metadata.emplace_back("layers_selected", selected.layers);
  if (!timesteps.empty()) metadata.emplace_back("timesteps", chosen.timesteps);
  else metadata.emplace_back("timesteps", std::string(timestep_index.empty() ? "all" : "by index"));
  metadata.emplace_back("timestep_index", !timestep_index.empty() ? timestep_index : std::string(timesteps.empty() ? "all" : "by value"));
  metadata.emplace_back("timesteps_selected", selected.timesteps);
}

void DropNonFiniteOption::add_to(po::options_description& options) {
  options.add_options()("drop-nonfinite", po::bool_switch(&drop_non_finite),
                        "leave out every sample holding a NaN or Inf (and its pairs) instead of stopping; the count is printed and recorded");
}

void DropNonFiniteOption::add_metadata(io::Metadata& metadata, std::int64_t dropped_samples) const {
  metadata.emplace_back("drop_nonfinite", drop_non_finite);
  metadata.emplace_back("dropped_samples", dropped_samples);
}

// "512M", "2G", "1.5G", "65536" (bytes); K/M/G/T are powers of 1024; an optional B or iB may follow.
std::uint64_t parse_memory_size(const std::string& text) {
  const auto fail = [&] {
    return UsageError(fmt::format("--memory: '{}' is not a size; expected e.g. 512M, 2G or 65536 (bytes)", text));
  };
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (...) {
    throw fail();
  }
  std::string suffix = text.substr(used);
  for (auto& c : suffix) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (suffix.size() > 1 && (suffix.ends_with("IB") || suffix.ends_with("B")))
    suffix = suffix.substr(0, suffix.size() - (suffix.ends_with("IB") ? 2 : 1));
  const std::string units = "KMGT";
  double scale = 1;
  if (suffix.size() == 1 && units.find(suffix[0]) != std::string::npos) scale = std::pow(1024.0, 1 + units.find(suffix[0]));
  else if (!suffix.empty() && suffix != "B") throw fail();
  const double bytes = value * scale;
  if (!(bytes >= 1) || !std::isfinite(bytes) || bytes > 1e18) throw fail();
  return static_cast<std::uint64_t>(bytes);
}

void SweepMemoryOption::add_to(po::options_description& options) {
  options.add_options()("memory", po::value(&memory)->default_value(memory),
                        "bound on the sweep's memory, e.g. 512M, 2G (K/M/G = 1024^n bytes); 'auto': 90% of the "
                        "physical memory. A sweep that needs more stops before any read, naming the slab (exit 2)");
}

std::uint64_t SweepMemoryOption::bytes() const {
  if (memory != "auto") return parse_memory_size(memory);
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? static_cast<std::uint64_t>(0.9 * static_cast<double>(pages) * static_cast<double>(page)) : 0;
}

int ThreadsOption::default_threads() {
  unsigned cores = std::clamp(std::thread::hardware_concurrency(), 1u, 256u);
  // Ranks of an MPI job share their node's cores: each takes its part (the launchers say how many
  // ranks run on this node).
  if (const auto* split = job_split(); split && split->ranks() > 1)
    for (const char* name : {"OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS_PER_NODE"})
      if (const char* value = std::getenv(name); value && std::atoi(value) > 0) {
        cores = std::max(1u, cores / static_cast<unsigned>(std::atoi(value)));
        break;
      }
  return static_cast<int>(cores);
}

void ThreadsOption::add_to(po::options_description& options) {
  options.add_options()("threads", po::value(&threads)->default_value(threads),
                        "worker threads, default all cores (under MPI: per rank, the node's cores divided among its ranks); results identical for any value");
}

void ThreadsOption::check() const {
  if (threads < 1 || threads > 256) throw UsageError(fmt::format("--threads: expected 1 to 256, got {}", threads));
}

void MetricModelOptions::add_to(po::options_description& options) {
  options.add_options()(",C", number_value(&C), "SVM regularisation constant C")(
      "center", po::bool_switch(&center), "textbook PCA: subtract the mean contrastive direction first")(
      "scale", po::value(&scale)->default_value(scale), "scaling of the projected points: rms, standardize or none")(
      "components", po::value(&components)->default_value(components), "number of principal directions k")(
      "svm-tolerance", number_value(&svm_tolerance), "relative duality gap at which the SVM stops");
}

void MetricModelOptions::apply_to(analysis::MetricOptions& options) const {
  options.svm.C = C;
  options.svm.tolerance = svm_tolerance;
  options.pca.k = components;
  options.pca.center = center;
  options.scaling = analysis::parse_point_scaling(scale);
}

void MetricModelOptions::add_metadata(io::Metadata& metadata) const {
  metadata.emplace_back("C", C);
  metadata.emplace_back("center", center);
  metadata.emplace_back("scale", scale);
  metadata.emplace_back("components", std::int64_t{components});
  metadata.emplace_back("svm_method", "conjugate-gradient descent on a smoothed hinge with continuation, exact KKT polish, certified by the duality gap");
  metadata.emplace_back("svm_tolerance", svm_tolerance);
  metadata.emplace_back("pairing", "explicit pairs if present; by index if N+ = N-; else cyclic (k mod N+, k mod N-)");
}

void ChanceCliOptions::add_to(po::options_description& options) {
  options.add_options()("seed", seed_value(seed, "--seed"), "random seed of the permutations and the CV folds (the PCA and SVM are exact)")(
      "permutations", po::value(&permutations)->default_value(permutations),
      "relabelled copies per row for the chance level and p-values (0: none; README.md, \"Chance level\")")(
      "cv", po::value(&cv_folds)->default_value(cv_folds), "F-fold held-out loss over pairs (0: none; 5 is a good choice; a set with fewer than F pairs uses one fold per pair)")(
      "alpha", number_value(&alpha), "significance level of beats_chance and of the steerable / group decisions")(
      "save-null", po::bool_switch(&save_null), "also write every permutation's labels and the CV folds into OUT.h5");
}

analysis::ChanceOptions ChanceCliOptions::chance() const {
  analysis::ChanceOptions chance;
  chance.permutations = permutations;
  chance.cv_folds = cv_folds;
  chance.seed = seed;
  chance.keep_null_labels = save_null;
  return chance;
}

void ChanceCliOptions::add_metadata(io::Metadata& metadata) const {
  metadata.emplace_back("seed", seed);
  metadata.emplace_back("permutations", std::int64_t{permutations});
  metadata.emplace_back("null", permutations > 0 ? "sign-flip of d_k within pairs where every sample is in at most one pair, else label "
                                                   "permutation within each task (column 'null'); p = (1 + #{null <= observed}) / (K + 1)"
                                                 : "none");
  metadata.emplace_back("cv_folds", std::int64_t{cv_folds});
  metadata.emplace_back("alpha", alpha);
  metadata.emplace_back("save_null", save_null);
}

}  // namespace wam::cli
