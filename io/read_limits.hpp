#pragma once
// Limits the dump reader holds files to, for writers that must produce files it accepts.
#include <cstddef>
#include <cstdint>

namespace wam::io {

// Largest declared dataset size accepted (bytes); WAM_MAX_DATASET_BYTES overrides it. Default 2^40.
std::uint64_t max_declared_bytes();

// Halves a float16 read converts at a time: 512 Ki values (1 MiB), the memory it holds per reading
// thread beyond the floats it returns (io/float16_read.hpp).
inline constexpr std::size_t kFloat16BlockValues = std::size_t{1} << 19;

}  // namespace wam::io
