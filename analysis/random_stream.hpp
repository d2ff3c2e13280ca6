#pragma once
// Counter-based random numbers (SplitMix64) for the permutation null and the CV folds: the
// stream of one (seed, key, index) is the same on every thread and in every order of work, which
// makes the results identical for any thread count.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/fnv1a.hpp"

namespace wam::analysis {

class RandomStream {
 public:
  RandomStream(std::uint64_t seed, std::uint64_t key, std::uint64_t index)
      : state_(mix(mix(seed ^ 0x6a09e667f3bcc908ull) ^ key) ^ mix(index + 0x3c6ef372fe94f82bull)) {}

  std::uint64_t next() {
    state_ += 0x9e3779b97f4a7c15ull;
    return mix(state_);
  }
  bool coin() { return (next() >> 63) != 0; }
  // Uniform in [0, n), n >= 1 (modulo bias below n / 2^64).
  std::uint64_t below(std::uint64_t n) { return next() % n; }
  // Fisher-Yates shuffle.
  template <class T>
  void shuffle(std::vector<T>& values) {
    for (std::size_t i = values.size(); i > 1; --i) std::swap(values[i - 1], values[below(i)]);
  }

  static std::uint64_t mix(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }

 private:
  std::uint64_t state_;
};

// A key for a task set from its names (FNV-1a), so that its flips do not depend on its position.
inline std::uint64_t stream_key(std::string_view text) {
  std::uint64_t digest = io::kFnv1aOffset;
  for (unsigned char c : text) io::fnv1a_mix(digest, c);
  return digest;
}

// The key of a task set's streams: its names (model, perturbation, then each task) joined by
// newlines. The sweeps (plan_metric_sweep) and the binding's separability(names=...) both use it,
// so that a row of one equals the row of the other.
inline std::uint64_t task_set_key(const std::vector<std::string>& names) {
  std::string joined;
  for (std::size_t i = 0; i < names.size(); ++i) (joined += i ? "\n" : "") += names[i];
  return stream_key(joined);
}

}  // namespace wam::analysis
