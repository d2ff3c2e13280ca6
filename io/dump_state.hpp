#pragma once
// Internal to io/: the open handles behind a DumpSet.
#include <string>
#include <vector>

#include "wamsep/dump_format.hpp"
#include "wamsep/dump_reader.hpp"
#include "io/hdf5_handle.hpp"
#include "io/hdf5_util.hpp"

namespace wam::io {

struct OpenDatasets {
  Hdf5Handle pos, neg, pos_rows, neg_rows;
  bool float16 = false, float16_rows = false;  // read raw and widened by us: HDF5's own float16 conversion runs at ~60 MB/s
};

struct DumpSet::State {
  std::vector<FileInfo> files;
  std::vector<Hdf5Handle> file_handles;
  std::vector<TaskEntry> entries;
  std::vector<OpenDatasets> datasets;  // parallel to entries
  // The memory type float16 datasets are read through. The validator lets only IEEE binary16 through
  // as float16 (is_ieee_float_type): a big-endian file's halves are byte-swapped by HDF5, exactly.
  Hdf5Handle float16_type = make_float16_type();
};

// Validates one file's structure, appending its entries (with open dataset handles) to `state`
// and every problem found to `problems`. Returns false if the file could not be used at all.
bool load_dump_file(const std::string& path, DumpSet::State& state, std::vector<std::string>& problems);
// The same for a file held in memory (HDF5's core driver); `name` stands for the path in messages.
bool load_dump_image(const std::string& name, const void* data, std::size_t size, DumpSet::State& state,
                     std::vector<std::string>& problems);
// The part both share: opens the file through `fapl` and validates it. `file_size`: its bytes.
bool load_opened_file(const std::string& path, std::uint64_t file_size, hid_t fapl, DumpSet::State& state,
                      std::vector<std::string>& problems);

// Checks that the files agree with each other (no duplicate tasks; same module, layers,
// timesteps and D within a model).
void check_files_agree(const DumpSet::State& state, std::vector<std::string>& problems);

// Problems name objects of the file, whose names may hold control bytes: every problem leaves
// io through this (problems[first..] made one printable line each, io/printable_text.hpp).
void make_printable(std::vector<std::string>& problems, std::size_t first);

}  // namespace wam::io
