#pragma once
// Synthetic activation dumps with planted ground truth, for tests, benchmarks and the example.
// Deterministic by seed; written slab by slab, so memory stays bounded whatever the size.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace wam::analysis {

struct SyntheticDumpSpec {
  std::string model = "synthetic-wam";
  std::string module = "action";
  std::vector<std::string> perturbations = {"camera"};
  int tasks = 10;
  int layers = 28;
  int timesteps = 5;
  int pairs = 30;          // N+ = N- = pairs, paired by index
  int dim = 2048;          // D
  int rows = 0;            // R unpooled rows per sample; 0 = pooled sets only
  // Tasks sharing one perturbation direction; tasks in no group have no separable direction.
  std::vector<std::vector<int>> groups = {{0, 2, 4, 5, 9}, {1, 3, 7}};
  double strength = 1.0;   // peak shift along the group direction, in units of the layer scale
  std::string dtype = "float32";
  bool gzip = false;
  bool checksum = true;    // fletcher32 per chunk
  std::uint64_t seed = 1;
  std::string command;     // the command line that made it, stored in the file
};

// Planted strength of the shift at (layer position, timestep position): a ramp that peaks in the
// intermediate layers and falls off towards the final block, modulated over timesteps.
double planted_strength(const SyntheticDumpSpec& spec, int layer_position, int timestep_position);

// Writes the dump to `path` (atomically). `progress(done, total)` is called after each slab.
void write_synthetic_dump(const std::string& path, const SyntheticDumpSpec& spec,
                          const std::function<void(std::int64_t, std::int64_t)>& progress = {});

// Throws ParameterError naming the field (Parameter::synth_tasks, synth_dim, synth_dtype, ...) when
// `spec` cannot be written. write_synthetic_dump checks it first; callers may check before parsing
// the groups against spec.tasks.
void check_synthetic_spec(const SyntheticDumpSpec& spec);

// Parses "0,2,4,5,9;1,3,7" into groups of task indices in 0..tasks-1; throws ParameterError
// (Parameter::synth_groups) on bad syntax, an index out of range or one named twice.
std::vector<std::vector<int>> parse_groups(const std::string& text, int tasks);

}  // namespace wam::analysis
