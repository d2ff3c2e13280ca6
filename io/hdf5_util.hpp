#pragma once
// Small typed helpers over the HDF5 C API. Each returns std::nullopt (or false) instead of
// throwing, so the validator can collect every problem of a file rather than stop at the first.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "wamsep/dump_format.hpp"
#include "io/hdf5_handle.hpp"
#include "io/read_limits.hpp"

namespace wam::io {

bool link_exists(hid_t location, const std::string& name);
// A fixed-length string is read whole, less its trailing padding: a NUL byte inside it is kept
// (for the caller to refuse) rather than ending the string there.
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

// Storage checks made on every dataset before any of its values is read: no external raw
// storage, no virtual layout, chunk rank and dims in range, declared size under the cap and
// (where HDF5 can tell) stored as declared, no filter that is not built in. Returns the reason
// for refusing it, or nullopt when it is safe to read. `file_size`: bytes of the file on disk.
std::optional<std::string> refuse_storage(hid_t dataset, std::uint64_t file_size);
// The first cell of a chunked dataset's chunk grid (its element offset) that the chunk index does
// not resolve to a stored chunk, or nullopt when every cell does. The lookup is the one a read
// makes (H5Dget_chunk_storage_size): a cell it misses reads as the fill value, without an error.
// With refuse_storage's count (stored chunks == grid cells) every cell is stored exactly once:
// a damaged B-tree key that moves a chunk off the grid or hides it is found before any read.
std::optional<std::vector<hsize_t>> find_unindexed_chunk(hid_t dataset);
// A plain IEEE binary16/32/64 float of either byte order (HDF5 converts big-endian on read).
bool is_ieee_float_type(hid_t type);
// Property lists for opening objects: external links refused by a traversal callback,
// external / virtual raw-data prefixes pointed nowhere. Both keep the chunk cache off.
Hdf5Handle make_safe_link_access();
Hdf5Handle make_safe_dataset_access();

// The float16 file type h5py writes for numpy.float16 (IEEE binary16, little endian).
Hdf5Handle make_float16_type();

}  // namespace wam::io
