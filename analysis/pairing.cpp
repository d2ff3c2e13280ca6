#include "analysis/pairing.hpp"

#include <algorithm>

namespace wam::analysis {

Pairing contrast_pairs(const io::TaskEntry& entry) {
  Pairing pairing;
  if (!entry.pairs.empty()) {
    pairing.rule = PairingRule::explicit_pairs;
    pairing.pairs = entry.pairs;
    return pairing;
  }
  pairing.rule = entry.n_pos == entry.n_neg ? PairingRule::by_index : PairingRule::cyclic;
  const std::int64_t count = std::max(entry.n_pos, entry.n_neg);
  for (std::int64_t k = 0; k < count; ++k) pairing.pairs.emplace_back(k % entry.n_pos, k % entry.n_neg);
  return pairing;
}

const char* pairing_name(PairingRule rule) {
  switch (rule) {
    case PairingRule::explicit_pairs: return "explicit";
    case PairingRule::by_index: return "by-index";
    case PairingRule::cyclic: return "cyclic";
  }
  return "?";
}

}  // namespace wam::analysis
