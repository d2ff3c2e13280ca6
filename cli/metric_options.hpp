#pragma once
// The options shared by every command that runs the separability metric: the option groups of
// cli/option_groups.hpp, composed (their members read as the command's: metric.files, metric.alpha).
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"
#include "cli/command.hpp"
#include "cli/option_groups.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

// The selected task groups, the layers and timesteps they read, and what selecting them dropped
// (--drop-nonfinite).
struct SelectedGroups {
  std::vector<analysis::TaskGroup> groups;
  std::int64_t dropped_samples = 0;
  SelectedAxes axes;
};

// What a run found that its metadata records besides the options.
struct RunRecord {
  std::int64_t dropped_samples = 0;   // SelectedGroups::dropped_samples
  std::vector<std::string> warnings;  // note_warnings
  SelectedAxes axes;                  // SelectedGroups::axes
};

struct MetricCliOptions : InputOptions,
                          SelectionOptions,
                          MetricModelOptions,
                          ChanceCliOptions,
                          DropNonFiniteOption,
                          ThreadsOption,
                          SweepMemoryOption {
  // Every group's options, in the order --help lists them.
  void add_to(po::options_description& options);
  // The selected task groups; with --drop-nonfinite, also finds the samples to drop (a pass over
  // the selected slabs) and says on stderr how many it dropped. Warns on stderr about each dump
  // narrower than --components (D < k: its rows use D directions).
  SelectedGroups task_groups(const io::DumpSet& dumps) const;
  // Validates: throws ParameterError (analysis::check_metric_options, parse_point_scaling) or UsageError.
  analysis::MetricOptions metric() const;
  // Prints each warning about the sweep's results on stderr (one line each) and returns them (for metadata()).
  std::vector<std::string> note_warnings(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                         const std::vector<analysis::TaskSet>& sets,
                                         const analysis::SweepResults& results) const;
  // The options that determine the results (not --threads, which never changes them), and what the run recorded.
  io::Metadata metadata(const std::string& command, const RunRecord& run) const;
};

}  // namespace wam::cli
