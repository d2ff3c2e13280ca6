#pragma once
// Typed writers over the HDF5 C API. Every failure throws InputError naming file and object.
#include <cstdint>
#include <string>
#include <vector>

#include "io/hdf5_handle.hpp"

namespace wam::io {

// An HDF5 file built in memory (the core driver without a backing store), for outputs written whole:
// HDF5 itself does no file I/O, so none of its closes can fail on a full disk or a file-size
// limit. (HDF5 1.10.8 frees a dataset whose close failed but keeps its ID; H5_term_library then
// closes it again at exit: SIGSEGV in H5D_close.) image() gives the bytes for a checked write.
class MemoryHdf5File {
 public:
  // `name` is only for messages and HDF5's table of open files; nothing is created under it.
  // The image grows by max(1 MiB, size_hint) bytes at a time: give about the data's size.
  explicit MemoryHdf5File(const std::string& name, std::size_t size_hint = 0);
  hid_t get() const { return file_.get(); }
  // Flushes and returns the file's bytes, then closes it. Throws InputError on failure.
  std::vector<char> image();

 private:
  std::string name_;
  Hdf5Handle file_;
};

// The property lists of every HDF5 file the project writes (DumpWriter, MemoryHdf5File): HDF5
// 1.10's file format, whose superblock, object headers, B-trees and heaps carry checksums, so that
// damaged metadata is an error instead of changed names or numbers or a crash (data/FORMAT.md),
// and a root group without timestamps (the same contents give the same bytes). With fixed-length
// strings (below) nothing of a file lives in the global heap, which no checksum covers.
Hdf5Handle make_checksummed_file_access();
Hdf5Handle make_untimed_file_create();

struct Hdf5Target {
  hid_t location;          // file or group
  const std::string& file; // for messages
};

// A fixed-length UTF-8 string: stored in the object header itself, not in the global heap (which
// has no checksum), so files with checksummed metadata (DumpWriter) protect it too.
void write_fixed_string_attribute(Hdf5Target target, const std::string& name, const std::string& value);
// Fixed-length UTF-8 strings (as long as the longest, NUL-padded), a 1-D attribute.
void write_fixed_strings_attribute(Hdf5Target target, const std::string& name, const std::vector<std::string>& values);
void write_integer_attribute(Hdf5Target target, const std::string& name, std::int64_t value);
void write_unsigned_attribute(Hdf5Target target, const std::string& name, std::uint64_t value);
void write_integers_attribute(Hdf5Target target, const std::string& name, const std::vector<std::int64_t>& values);
// The enum boolean (FALSE = 0, TRUE = 1 on int8: h5py reads it as numpy's bool).
void write_boolean_attribute(Hdf5Target target, const std::string& name, bool value);
void write_double_attribute(Hdf5Target target, const std::string& name, double value);
void write_doubles_attribute(Hdf5Target target, const std::string& name, const std::vector<double>& values,
                             const std::vector<std::uint64_t>& shape);

// Where a dataset's values are stored. `checksummed` (every result file): in the object header
// (compact) up to 32 KiB, where the header's checksum covers them, else in chunks of at most 1 MiB
// with fletcher32 checksums, so that a flipped bit anywhere in the file is an error on read.
// `dump_metadata` (DumpWriter's small datasets, as dumps have always had them): compact up to
// 32 KiB, else contiguous.
enum class DatasetStorage { checksummed, dump_metadata };

// Whole datasets from contiguous row-major buffers.
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const double* values, DatasetStorage storage = DatasetStorage::checksummed);
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const float* values, DatasetStorage storage = DatasetStorage::checksummed);
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const std::int64_t* values, DatasetStorage storage = DatasetStorage::checksummed);
// A scalar dataset (one value, compact; default link creation, no intermediate groups).
void write_scalar_dataset(Hdf5Target target, const std::string& name, double value);
void write_scalar_dataset(Hdf5Target target, const std::string& name, float value);
void write_scalar_dataset(Hdf5Target target, const std::string& name, std::int64_t value);
// Fixed-length UTF-8 strings, as long as the longest (at least 1 byte), NUL-padded; checksummed.
void write_strings_dataset(Hdf5Target target, const std::string& name, const std::vector<std::string>& values);
// The enum boolean of write_boolean_attribute; checksummed.
void write_booleans_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                            const std::vector<bool>& values);

Hdf5Handle create_group(Hdf5Target target, const std::string& name);
// Throws InputError "file: object: <what> failed" when status < 0.
void check_hdf5(long long status, const std::string& file, const std::string& object, const char* what);

}  // namespace wam::io
