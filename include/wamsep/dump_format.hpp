#pragma once
// The activation-dump format (data/FORMAT.md is the reference; keep the two in step).
#include <cstdint>
#include <string>
#include <vector>

namespace wam::io {

inline constexpr int kFormatVersion = 1;

namespace names {
inline constexpr const char* format_version = "format_version";  // root attribute, integer
inline constexpr const char* model = "model";                    // root attribute, string
inline constexpr const char* module = "module";                  // root attribute, string
inline constexpr const char* layers = "layers";                  // root dataset [L], integer
inline constexpr const char* timesteps = "timesteps";            // root dataset [T], float
inline constexpr const char* perturbations = "perturbations";    // root group
inline constexpr const char* pos = "pos";                        // [N+, L, T, D]
inline constexpr const char* neg = "neg";                        // [N-, L, T, D]
inline constexpr const char* pairs = "pairs";                    // optional [P, 2] integer
inline constexpr const char* pos_rows = "pos_rows";              // optional [N+, L, T, R, D]
inline constexpr const char* neg_rows = "neg_rows";              // optional [N-, L, T, R, D]
inline constexpr const char* pos_success = "pos_success";        // optional [N+] integer 0/1
inline constexpr const char* neg_success = "neg_success";        // optional [N-] integer 0/1
}  // namespace names

enum class Side { pos, neg };
inline const char* side_name(Side side) { return side == Side::pos ? "pos" : "neg"; }

struct DatasetLayout {
  std::string path;                   // HDF5 path inside the file
  std::vector<std::uint64_t> dims;
  std::vector<std::uint64_t> chunk;   // empty when contiguous
  std::string dtype;                  // "float16", "float32", "float64"
  std::vector<std::string> filters;   // e.g. "deflate", "shuffle", "fletcher32"
  std::uint64_t storage_bytes = 0;
};

// One (model, perturbation, task) of a dump: where it lives and its shapes.
struct TaskEntry {
  std::string model;
  std::string perturbation;
  std::string task;
  std::size_t file_index = 0;
  std::string group_path;
  std::int64_t n_pos = 0, n_neg = 0, dim = 0;
  std::int64_t rows_per_sample = 0;  // R; 0 when the dump has no unpooled rows
  DatasetLayout pos, neg;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;  // explicit pairs, empty if absent
  std::vector<std::uint8_t> pos_success, neg_success;        // empty if absent
  std::int64_t truth_group = -2;  // synth dumps: the planted group (-1: none); -2 when not stored
};

struct FileInfo {
  std::string path;
  std::string model;
  std::string module;
  int format_version = 0;
  std::vector<int> layers;
  std::vector<double> timesteps;
  std::int64_t dim = 0;
  std::uint64_t size_on_disk = 0;
};

}  // namespace wam::io
