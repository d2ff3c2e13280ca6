#include "analysis/work_split.hpp"

#include <algorithm>

namespace wam::analysis {
std::pair<std::size_t, std::size_t> share_of(std::size_t count, int rank, int ranks) {
  const auto r = static_cast<std::size_t>(std::max(rank, 0)), n = static_cast<std::size_t>(std::max(ranks, 1));
  const std::size_t base = count / n, extra = count % n;  // ranks n - extra .. n - 1 take base + 1
  const auto start = [&](std::size_t i) { return i * base + (i > n - extra ? i - (n - extra) : 0); };
  return {start(r), start(r + 1)};
}

}  // namespace wam::analysis
