// wam-separability synth -o FILE : a synthetic dump with planted groups and per-layer strength.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sstream>

#include "analysis/synthetic_dump.hpp"
#include "cli/command.hpp"
#include "cli/option_lists.hpp"
#include "cli/output_option.hpp"
#include "cli/progress.hpp"

namespace wam::cli {

int run_synth(const std::vector<std::string>& args) {
  analysis::SyntheticDumpSpec spec;
  std::string output, perturbations = "camera", groups = "0,2,4,5,9;1,3,7";
  po::options_description options("synth options");
  options.add_options()("output,o", po::value(&output)->required(), "output dump file (.h5)")(
      "model", po::value(&spec.model)->default_value(spec.model), "model name attribute")(
      "module", po::value(&spec.module)->default_value(spec.module), "module attribute (action, video, ...)")(
      "perturbations", po::value(&perturbations)->default_value(perturbations), "comma-separated perturbation names")(
      "n-tasks", po::value(&spec.tasks)->default_value(spec.tasks), "number of tasks (task_0, task_1, ...)")(
      "n-layers", po::value(&spec.layers)->default_value(spec.layers), "number of layers L (layers 0 to L-1)")(
      "n-timesteps", po::value(&spec.timesteps)->default_value(spec.timesteps), "number of denoising timesteps T")(
      "pairs", po::value(&spec.pairs)->default_value(spec.pairs), "samples per side N (paired by index)")(
      "dim", po::value(&spec.dim)->default_value(spec.dim), "activation width D")(
      "rows", po::value(&spec.rows)->default_value(spec.rows), "unpooled rows per sample R (0 = none)")(
      "groups", po::value(&groups)->default_value(groups),
      "planted task groups, ';' between groups, ',' between tasks; 'none' for no shared structure")(
      "strength", number_value(&spec.strength), "peak shift along a group's direction")(
      "dtype", po::value(&spec.dtype)->default_value(spec.dtype), "float16, float32 or float64")(
      "gzip", po::bool_switch(&spec.gzip), "compress with shuffle + gzip (slow to read; see FORMAT.md)")(
      "no-checksum", po::bool_switch(), "omit the fletcher32 chunk checksums (faster reads, no damage detection)")(
      "seed", seed_value(spec.seed, "--seed"), "random seed");
  po::variables_map values;
  if (!parse_options("synth", "-o FILE [options]", options, "", args, values)) return kExitOk;
  check_output_option(output, OutputKind::file);
  spec.checksum = !values["no-checksum"].as<bool>();
  spec.perturbations.clear();
  std::stringstream names(perturbations);
  for (std::string name; std::getline(names, name, ',');) spec.perturbations.push_back(name);
  // --n-tasks before --groups is parsed against it, --dim after, against the groups given (ParameterError: exit 2).
  spec.groups.clear();
  analysis::check_synthetic_spec(spec);
  spec.groups = groups == "none" ? std::vector<std::vector<int>>{} : analysis::parse_groups(groups, spec.tasks);
  analysis::check_synthetic_spec(spec);
  spec.command = fmt::format("wam-separability synth {}", fmt::join(args, " "));
  Progress progress("synth", "cells");
  analysis::write_synthetic_dump(output, spec, [&](std::int64_t done, std::int64_t total) { progress.update(done, total); });
  return kExitOk;
}

}  // namespace wam::cli
