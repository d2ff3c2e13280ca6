#pragma once
// Which pos sample is matched with which neg sample (data/FORMAT.md, "Pairing rule").
#include <cstdint>
#include <utility>
#include <vector>

#include "wamsep/dump_format.hpp"

namespace wam::analysis {

enum class PairingRule { explicit_pairs, by_index, cyclic };

struct Pairing {
  PairingRule rule = PairingRule::by_index;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;  // (pos index, neg index)
};

// Explicit pairs if the dump has them; N+ = N-: by index; otherwise cyclic, pair k =
// (k mod N+, k mod N-) for k < max(N+, N-), so that no sample of either side is dropped.
Pairing contrast_pairs(const io::TaskEntry& entry);
const char* pairing_name(PairingRule rule);

}  // namespace wam::analysis
