#pragma once
// Warnings about results that are weak by construction: too few pairs, cyclic pairing of
// unequal sides, rank-deficient contrast sets. One line each, for stderr and the outputs.
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"

namespace wam::analysis {

// Below this many pairs a set's training loss is optimistic (a 3-D PCA fitted to N d_k and an SVM
// on 2N points) and its sign-flip null has at most 2^N distinct relabellings.
inline constexpr std::int64_t kFewPairs = 10;

std::vector<std::string> sweep_warnings(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                        const std::vector<TaskSet>& sets, const SweepResults& results, int k);

}  // namespace wam::analysis
