#pragma once
// Typed writers over the HDF5 C API. Every failure throws InputError naming file and object.
#include <cstdint>
#include <string>
#include <vector>

#include "io/hdf5_handle.hpp"

namespace wam::io {

struct Hdf5Target {
  hid_t location;          // file or group
  const std::string& file; // for messages
};

void write_string_attribute(Hdf5Target target, const std::string& name, const std::string& value);
// A fixed-length UTF-8 string: stored in the object header itself, not in the global heap (which
// has no checksum), so files with checksummed metadata (DumpWriter) protect it too.
void write_fixed_string_attribute(Hdf5Target target, const std::string& name, const std::string& value);
void write_integer_attribute(Hdf5Target target, const std::string& name, std::int64_t value);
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
void write_strings_dataset(Hdf5Target target, const std::string& name, const std::vector<std::string>& values);

Hdf5Handle create_group(Hdf5Target target, const std::string& name);
// Throws InputError "file: object: <what> failed" when status < 0.
void check_hdf5(long long status, const std::string& file, const std::string& object, const char* what);

}  // namespace wam::io
