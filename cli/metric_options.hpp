#pragma once
// The options shared by every command that runs the separability metric.
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

struct MetricCliOptions {
  std::vector<std::string> files;
  std::string perturbations, tasks, layers, timesteps;
  double C = 10.0;
  bool center = false;
  std::string scale = "rms";
  int components = 3;
  std::uint64_t seed = analysis::kDefaultSeed;
  int permutations = analysis::kDefaultPermutations;
  int cv_folds = 0;
  double alpha = 0.05;
  bool save_null = false;
  int threads = default_threads();
  double svm_tolerance = 1e-7;
  bool drop_non_finite = false;
  std::int64_t dropped_samples = 0;  // set by task_groups with --drop-nonfinite
  std::vector<std::string> warnings;  // set by note_warnings: printed once, recorded in metadata()
  ContainmentOptions containment;

  void add_to(po::options_description& options);
  analysis::SweepSelection selection() const;
  // The selected task groups; with --drop-nonfinite, also finds the samples to drop (a pass over
  // the selected slabs) and says on stderr how many it dropped. Warns on stderr about each dump
  // narrower than --components (D < k: its rows use D directions).
  std::vector<analysis::TaskGroup> task_groups(const io::DumpSet& dumps);
  static int default_threads();  // the machine's hardware threads
  // Validates: throws ParameterError (analysis::check_metric_options, parse_point_scaling) or UsageError.
  analysis::MetricOptions metric() const;
  io::DumpSet open_dumps() const;           // the files, validated in child processes unless --trusted
  // Prints each warning about the sweep's results on stderr (one line each) and keeps them for metadata().
  void note_warnings(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                     const std::vector<analysis::TaskSet>& sets, const analysis::SweepResults& results);
  // The options that determine the results (not --threads, which never changes them), and the warnings.
  io::Metadata metadata(const std::string& command) const;
};

}  // namespace wam::cli
