#pragma once
// Opens one or more activation dumps, validates their structure against the format (FORMAT.md)
// and reads (layer, timestep) slabs. Not thread-safe: read from one thread.
#include <memory>
#include <string>
#include <vector>

#include "wamsep/dump_format.hpp"

namespace wam::io {

class DumpSet {
 public:
  // Opens and validates every file. Throws InputError carrying the first problem found
  // (one line: file, object, what was expected), plus how many more there are.
  static DumpSet open(const std::vector<std::string>& paths);
  // Opens what it can and records every problem found in `problems` instead of throwing.
  static DumpSet open_collecting(const std::vector<std::string>& paths, std::vector<std::string>& problems);
  // The same for one dump held in memory (HDF5's core driver): `name` stands
  // for the file's path in messages. For the fuzzer and for readers that already hold the bytes.
  static DumpSet open_image(const std::string& name, const void* data, std::size_t size,
                            std::vector<std::string>& problems);

  DumpSet(DumpSet&&) noexcept;
  DumpSet& operator=(DumpSet&&) noexcept;
  ~DumpSet();

  const std::vector<FileInfo>& files() const;
  const std::vector<TaskEntry>& entries() const;
  const FileInfo& file_of(const TaskEntry& entry) const { return files()[entry.file_index]; }

  // Pooled activations of one side at (layer position, timestep position): n x D floats, row-major,
  // into `out`. Throws InputError on a read failure, or a non-finite value unless the caller defers
  // that check (a computation that sees every value and detects non-finite input itself, then
  // calls require_finite_pooled on the values for the precise message).
  enum class FiniteCheck { now, deferred };
  void read_pooled(std::size_t entry, Side side, int layer_position, int timestep_position, float* out,
                   FiniteCheck check = FiniteCheck::now) const;
  // Throws the InputError that read_pooled would have thrown for these values, if any is non-finite.
  void require_finite_pooled(std::size_t entry, Side side, int layer_position, int timestep_position,
                             const float* values) const;
  // The samples (ascending) of one side that hold a non-finite value in any of the given slabs.
  std::vector<std::int64_t> non_finite_samples(std::size_t entry, Side side, const std::vector<int>& layer_positions,
                                               const std::vector<int>& timestep_positions) const;
  // Unpooled rows of samples [first, first + count) at one (layer, timestep): count x R x D floats.
  void read_rows(std::size_t entry, Side side, std::int64_t first_sample, std::int64_t count, int layer_position,
                 int timestep_position, float* out, FiniteCheck check = FiniteCheck::now) const;
  // Reads every value of an entry's datasets and reports non-finite values and read failures.
  std::vector<std::string> scan_values(std::size_t entry) const;
  // Layouts data/FORMAT.md advises against (chunks that split a slab read, gzip on a large dump,
  // variable-length string attributes): one printable line each, naming the file and the object.
  // Reads metadata only.
  std::vector<std::string> layout_warnings() const;

  struct State;  // defined in io/dump_state.hpp, internal to io/

 private:
  explicit DumpSet(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace wam::io
