#include "wamsep/version.hpp"
#include "cli/metric_options.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/sweep_warnings.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

void MetricCliOptions::add_to(po::options_description& options) {
  add_files_to(options);
  SelectionOptions::add_to(options);
  MetricModelOptions::add_to(options);
  ChanceCliOptions::add_to(options);
  DropNonFiniteOption::add_to(options);
  ThreadsOption::add_to(options);
  SweepMemoryOption::add_to(options);
  add_containment_to(options);
}

SelectedGroups MetricCliOptions::task_groups(const io::DumpSet& dumps) const {
  SelectedGroups selected{analysis::select_task_groups(dumps, selection()), 0, {}};
  selected.axes = selected_axes(dumps, selected.groups);
  for (const auto& file : dumps.files())
    if (file.dim < components)
      fmt::print(stderr, "wam-separability: warning: {}: D = {} is less than --components {}; its rows use {} principal direction{} (column 'components')\n",
                 file.path, file.dim, components, file.dim, file.dim == 1 ? "" : "s");
  if (drop_non_finite) {
    try {
      selected.dropped_samples = analysis::drop_non_finite_samples(dumps, selected.groups);
    } catch (const InputError& error) {
      throw InputError(fmt::format("--drop-nonfinite: {}", error.what()));
    }
    const auto dropped_samples = selected.dropped_samples;
    fmt::print(stderr, "wam-separability: --drop-nonfinite: dropped {} sample{} holding non-finite values\n", dropped_samples,
               dropped_samples == 1 ? "" : "s");
  }
  return selected;
}

analysis::MetricOptions MetricCliOptions::metric() const {
  if (files.empty()) throw UsageError("no dump file given; expected one or more .h5 activation dumps");
  analysis::MetricOptions options;
  options.chance = chance();
  MetricModelOptions::apply_to(options);
  analysis::check_metric_options(options);  // ParameterError: -C, --components, --svm-tolerance, --permutations, --cv
  ThreadsOption::check();
  options.memory_bytes = SweepMemoryOption::bytes();
  if (!(alpha > 0) || !(alpha < 1)) throw UsageError(fmt::format("--alpha: expected a number in (0, 1), got {}", alpha));
  containment.check();
  return options;
}

std::vector<std::string> MetricCliOptions::note_warnings(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                                         const std::vector<analysis::TaskSet>& sets,
                                                         const analysis::SweepResults& results) const {
  auto warnings = analysis::sweep_warnings(dumps, groups, sets, results, components);
  for (const auto& w : warnings) fmt::print(stderr, "wam-separability: warning: {}\n", w);
  return warnings;
}

io::Metadata MetricCliOptions::metadata(const std::string& command, const RunRecord& run) const {
  io::Metadata metadata{{"tool", kToolVersion}, {"command", command}};
  InputOptions::add_metadata(metadata);
  SelectionOptions::add_metadata(metadata, run.axes);
  MetricModelOptions::add_metadata(metadata);
  ChanceCliOptions::add_metadata(metadata);
  DropNonFiniteOption::add_metadata(metadata, run.dropped_samples);
  metadata.emplace_back("warnings", run.warnings);
  return metadata;
}

}  // namespace wam::cli
