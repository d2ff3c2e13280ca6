#pragma once
// Reading a float16 dataset's hyperslab as floats without holding the whole selection's halves.
#include <cstddef>
#include <vector>

#include "io/hdf5_handle.hpp"
#include "io/read_limits.hpp"

namespace wam::io {

// Reads [start, start + count) of `dataset` (whose dataspace is `file_space`; its selection is
// changed) into `out` as floats, row-major in the selection's shape. The halves are read through
// `half_type` (IEEE binary16, little endian: make_float16_type) a block of at most `block_values`
// at a time and widened into `out`. Returns false if HDF5 fails (out then holds part of the values).
bool read_float16_hyperslab(hid_t dataset, hid_t file_space, hid_t half_type, const std::vector<hsize_t>& start,
                            const std::vector<hsize_t>& count, float* out,
                            std::size_t block_values = kFloat16BlockValues);

}  // namespace wam::io
