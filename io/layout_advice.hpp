#pragma once
// What DumpSet::layout_warnings (io/layout_advice.cpp) assumes about read speeds, and when a
// gzip-compressed dump counts as large.
#include <cstdint>

namespace wam::io {

// Measured on these machines (SPEC.md, FORMAT.md "Chunking and compression"), in values delivered:
// HDF5's deflate + shuffle decoding, and an uncompressed read from the page cache.
inline constexpr double kGzipReadBytesPerSecond = 0.2e9;
inline constexpr double kUncompressedReadBytesPerSecond = 10e9;

// Gzip-compressed activations of at least this many bytes of values (decoded) get a warning:
// by default 2e8, one second of decoding per sweep; WAM_GZIP_WARNING_BYTES overrides it.
std::uint64_t gzip_warning_bytes();

}  // namespace wam::io
