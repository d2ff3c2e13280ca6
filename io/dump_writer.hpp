#pragma once
// Writes activation dumps in the format of data/FORMAT.md, slab by slab (bounded memory),
// to a temporary name that commit() renames into place.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wamsep/dump_format.hpp"

namespace wam::io {

struct DumpWriterOptions {
  std::string dtype = "float32";  // "float16", "float32" or "float64"; anything else: ParameterError
  bool gzip = false;              // deflate + shuffle: ~0.2 GB/s reads; off by default (FORMAT.md)
  bool fletcher32 = true;         // per-chunk checksums, verified on every read
};

class DumpWriter {
 public:
  DumpWriter(const std::string& path, const std::string& model, const std::string& module,
             const std::vector<int>& layers, const std::vector<double>& timesteps, const DumpWriterOptions& options);
  ~DumpWriter();
  DumpWriter(const DumpWriter&) = delete;
  DumpWriter& operator=(const DumpWriter&) = delete;

  // Creates /perturbations/<perturbation>/<task> with pos / neg (and pos_rows / neg_rows when rows > 0).
  void add_task(const std::string& perturbation, const std::string& task, std::int64_t n_pos, std::int64_t n_neg,
                std::int64_t dim, std::int64_t rows_per_sample);
  // All samples of one side at one (layer, timestep): n x D floats, row-major.
  void write_pooled(const std::string& perturbation, const std::string& task, Side side, int layer_position,
                    int timestep_position, const float* values);
  // One sample's unpooled rows at one (layer, timestep): R x D floats.
  void write_rows(const std::string& perturbation, const std::string& task, Side side, std::int64_t sample,
                  int layer_position, int timestep_position, const float* values);
  void write_pairs(const std::string& perturbation, const std::string& task,
                   const std::vector<std::pair<std::int64_t, std::int64_t>>& pairs);
  void write_success(const std::string& perturbation, const std::string& task, Side side,
                     const std::vector<std::uint8_t>& flags);

  // Attributes, on the root ("") or on a task group ("perturbation/task").
  void set_attribute(const std::string& object, const std::string& name, const std::string& value);
  void set_attribute(const std::string& object, const std::string& name, std::int64_t value);
  void set_attribute(const std::string& object, const std::string& name, const std::vector<double>& values,
                     const std::vector<std::uint64_t>& shape);

  // Flushes, closes and renames the file into place.
  void commit();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace wam::io
