#pragma once
// The option groups that several commands share, each declared once: its options (add_to, in the
// order --help lists them), its conversion to the library's types and what it records in an
// output's metadata. A command composes the groups it needs (cli/metric_options.hpp: the metric
// commands'; basis: input, selection and threads).
#include <cstdint>
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

// The dump files (the positional arguments) and how they are opened (--trusted, --timeout).
struct InputOptions {
  std::vector<std::string> files;
  ContainmentOptions containment;

  // "files"; required: boost refuses a command line without one (else the command checks).
  void add_files_to(po::options_description& options, bool required = false);
  void add_containment_to(po::options_description& options) { containment.add_to(options); }
  io::DumpSet open_dumps() const;  // the files, validated in child processes unless --trusted
  void add_metadata(io::Metadata& metadata) const;  // files
};

// What a selection chose in the dumps, for the outputs' metadata beside what was asked: the layers
// and timesteps read ([20, 25, 27]; per model, "m1: 0, 1; m2: 3, 7", where the models' differ).
struct SelectedAxes {
  io::Value layers, timesteps;  // lists, or text per model where the models' differ
};

// Which (perturbation, task, layer, timestep) cells a command reads.
struct SelectionOptions {
  std::string perturbations, tasks, layers, timesteps, timestep_index;
  std::vector<std::string> given;  // the options given on the command line ("--tasks", ...), by add_to's notifiers

  static constexpr const char* kLayersHelp =
      "layer indices and ranges, e.g. 0-9,27; a range selects the stored layers inside it (default: all stored)";
  void add_to(po::options_description& options, const char* layers_help = kLayersHelp);
  // Throws UsageError naming --layers, --timesteps or --timestep-index (also for both of the last two),
  // and naming any option given with a list that selects nothing (--tasks "", --tasks ,): leaving an
  // option out selects everything, an empty list is a mistake.
  analysis::SweepSelection selection() const;
  static SelectedAxes selected_axes(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups);
  // perturbations, tasks, layers, layers_selected, timesteps, timestep_index, timesteps_selected
  void add_metadata(io::Metadata& metadata, const SelectedAxes& selected) const;
};

// --drop-nonfinite: samples holding a NaN or Inf are left out instead of stopping the run.
struct DropNonFiniteOption {
  bool drop_non_finite = false;

  void add_to(po::options_description& options);
  // drop_nonfinite (a boolean) and dropped_samples (the count).
  void add_metadata(io::Metadata& metadata, std::int64_t dropped_samples) const;
};

// --threads (never changes the results, so recorded nowhere).
// "512M", "2G", "1.5G", "65536" (bytes); K/M/G/T are powers of 1024. Throws UsageError naming --memory.
std::uint64_t parse_memory_size(const std::string& text);

// --memory of the sweeps (separability, pairwise, analyze): MetricOptions::memory_bytes.
struct SweepMemoryOption {
  std::string memory = "auto";
  void add_to(po::options_description& options);
  std::uint64_t bytes() const;  // throws UsageError for a malformed size
};

struct ThreadsOption {
  int threads = default_threads();

  static int default_threads();  // the machine's hardware threads
  void add_to(po::options_description& options);
  void check() const;  // throws UsageError naming --threads
};

// The metric itself: the SVM, the PCA and the scaling of the projected points.
struct MetricModelOptions {
  double C = 10.0;
  bool center = false;
  std::string scale = "rms";
  int components = 3;
  double svm_tolerance = 1e-7;

  void add_to(po::options_description& options);
  // Into options.svm, options.pca and options.scaling (--scale checked there).
  void apply_to(analysis::MetricOptions& options) const;
  void add_metadata(io::Metadata& metadata) const;  // C ... svm_tolerance, pairing
};

// The chance level, the p-values and the held-out loss.
struct ChanceCliOptions {
  std::uint64_t seed = analysis::kDefaultSeed;
  int permutations = analysis::kDefaultPermutations;
  int cv_folds = 0;
  double alpha = 0.05;
  bool save_null = false;

  void add_to(po::options_description& options);
  analysis::ChanceOptions chance() const;
  void add_metadata(io::Metadata& metadata) const;  // seed ... alpha
};

}  // namespace wam::cli
