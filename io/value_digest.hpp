#pragma once
// A digest of the numbers a task entry holds, as the reader returns them: equal digests mean the
// same float32 values in the same places, whatever the storage (dtype, chunking, filters).
#include <cstdint>
#include <optional>
#include <string>

#include "wamsep/dump_reader.hpp"
#include "io/fnv1a.hpp"  // digest_text

namespace wam::io {

// 64-bit FNV-1a over the float32 values' little-endian bytes: pos then neg (by layer, timestep, sample, D),
// then pos_rows and neg_rows when present. nullopt when a value cannot be read or is not finite
// (DumpSet::scan_values says why).
std::optional<std::uint64_t> value_digest(const DumpSet& dumps, std::size_t entry);

}  // namespace wam::io
