#pragma once
// Limits the dump reader holds files to, for writers that must produce files it accepts.
#include <cstdint>

namespace wam::io {

// Largest declared dataset size accepted (bytes); WAM_MAX_DATASET_BYTES overrides it. Default 2^40.
std::uint64_t max_declared_bytes();

}  // namespace wam::io
