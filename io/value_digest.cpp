#include "io/value_digest.hpp"

#include <algorithm>
#include <cstring>
#include <vector>

#include "wamsep/error.hpp"
#include "io/read_trace.hpp"

namespace wam::io {
namespace {

// Byte by byte (the standard FNV-1a), least significant byte of each float32 first.
void mix(std::uint64_t& digest, const float* values, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    std::uint32_t bits;
    std::memcpy(&bits, values + i, sizeof bits);
    for (int byte = 0; byte < 4; ++byte) fnv1a_mix(digest, static_cast<unsigned char>(bits >> (8 * byte)));
  }
}

}  // namespace

std::optional<std::uint64_t> value_digest(const DumpSet& dumps, std::size_t entry_index) {
  const auto& entry = dumps.entries().at(entry_index);
  const auto& file = dumps.file_of(entry);
  const auto L = static_cast<int>(file.layers.size()), T = static_cast<int>(file.timesteps.size());
  const std::int64_t rows = std::max<std::int64_t>(1, entry.rows_per_sample);
  std::vector<float> buffer(static_cast<std::size_t>(std::max(entry.n_pos, entry.n_neg) * rows * entry.dim));
  std::uint64_t digest = kFnv1aOffset;
  try {
    for (Side side : {Side::pos, Side::neg}) {
      const std::int64_t n = side == Side::pos ? entry.n_pos : entry.n_neg;
      for (int l = 0; l < L; ++l)
        for (int t = 0; t < T; ++t) {
          trace_read(file.path, side == Side::pos ? entry.pos.path : entry.neg.path);  // progress, for inspect --deep
          dumps.read_pooled(entry_index, side, l, t, buffer.data());
          mix(digest, buffer.data(), static_cast<std::size_t>(n * entry.dim));
        }
    }
    if (entry.rows_per_sample > 0)
      for (Side side : {Side::pos, Side::neg}) {
        const std::int64_t n = side == Side::pos ? entry.n_pos : entry.n_neg;
        const std::string object = entry.group_path + "/" + (side == Side::pos ? names::pos_rows : names::neg_rows);
        for (int l = 0; l < L; ++l)
          for (int t = 0; t < T; ++t)
            for (std::int64_t s = 0; s < n; ++s) {
              trace_read(file.path, object);
              dumps.read_rows(entry_index, side, s, 1, l, t, buffer.data());
              mix(digest, buffer.data(), static_cast<std::size_t>(entry.rows_per_sample * entry.dim));
            }
      }
  } catch (const InputError&) {
    return std::nullopt;
  }
  return digest;
}

}  // namespace wam::io
