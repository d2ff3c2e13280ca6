#pragma once
// Where the contrast rows d = x+ - x- of a basis come from: one (task, layer, timestep) slab of a dump.
#include <cstddef>
#include <cstdint>

namespace wam::analysis {

struct ContrastSlab {
  std::size_t entry = 0;  // index into DumpSet::entries()
  int layer_position = 0;
  int timestep_position = 0;
  // The pairs used: [first_pair, first_pair + pair_count) of the slab's pairing; pair_count < 0: all
  // (run_basis_sweep on the ranks of a distributed job splits a slab's rows into chunks).
  std::int64_t first_pair = 0, pair_count = -1;
};

inline constexpr std::uint64_t kDefaultBasisMemory = std::uint64_t(512) << 20;  // 512 MiB

}  // namespace wam::analysis
