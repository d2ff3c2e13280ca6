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

// Whole datasets from contiguous row-major buffers. `compact`: values of up to 32 KiB are stored
// in the object header, where checksummed metadata (DumpWriter) protects them; larger ones are not.
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const double* values, bool compact = false);
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const float* values, bool compact = false);
void write_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                   const std::int64_t* values, bool compact = false);
// A scalar dataset (one value; default link creation, no intermediate groups).
void write_scalar_dataset(Hdf5Target target, const std::string& name, double value);
void write_scalar_dataset(Hdf5Target target, const std::string& name, float value);
void write_scalar_dataset(Hdf5Target target, const std::string& name, std::int64_t value);
// Fixed-length UTF-8 strings, as long as the longest (at least 1 byte), NUL-padded.
void write_strings_dataset(Hdf5Target target, const std::string& name, const std::vector<std::string>& values);
// The enum boolean of write_boolean_attribute.
void write_booleans_dataset(Hdf5Target target, const std::string& name, const std::vector<std::uint64_t>& shape,
                            const std::vector<bool>& values);

Hdf5Handle create_group(Hdf5Target target, const std::string& name);
// Throws InputError "file: object: <what> failed" when status < 0.
void check_hdf5(long long status, const std::string& file, const std::string& object, const char* what);

}  // namespace wam::io
