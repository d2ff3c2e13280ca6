#pragma once
// Small typed helpers over the HDF5 C API. Each returns std::nullopt (or false) instead of
// throwing, so the validator can collect every problem of a file rather than stop at the first.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/dump_format.hpp"
#include "io/hdf5_handle.hpp"

namespace wam::io {

bool link_exists(hid_t location, const std::string& name);
std::optional<std::string> read_string_attribute(hid_t object, const char* name);
std::optional<std::int64_t> read_integer_attribute(hid_t object, const char* name);

// Dataset shape and storage facts; nullopt when the object is not a readable dataset.
std::optional<DatasetLayout> describe_dataset(hid_t dataset, const std::string& path);
// "float16/32/64", "int", "string", "compound", ... (a word for messages).
std::string describe_type(hid_t type);
bool is_float_type(hid_t type);
bool is_integer_type(hid_t type);

// Whole 1-D or 2-D small datasets converted to the requested memory type.
std::optional<std::vector<std::int64_t>> read_integers(hid_t dataset);
std::optional<std::vector<double>> read_doubles(hid_t dataset);

// Names of the links in a group, in natural order ("task_2" before "task_10").
std::vector<std::string> list_children(hid_t group);
bool natural_less(const std::string& a, const std::string& b);

// The float16 file type h5py writes for numpy.float16 (IEEE binary16, little endian).
Hdf5Handle make_float16_type();

}  // namespace wam::io
