#pragma once
// The positions along a dump's /layers or /timesteps that a selection names (SweepSelection and
// the layer groups of plan_basis_jobs share these rules: wamsep/metric_sweep.hpp, IndexRange).
#include <string>
#include <vector>

#include "wamsep/error.hpp"
#include "wamsep/metric_sweep.hpp"

namespace wam::analysis {

// The positions in `layers` (the /layers of the file at `path`) of the wanted layers: a single
// value must be stored, a range selects the stored layers inside it and must hold one. In the
// order asked (a range's in stored order), each position once; every position when `wanted` is
// empty. Throws ParameterError(parameter).
std::vector<int> layer_positions(const std::vector<int>& layers, const std::vector<IndexRange>& wanted, Parameter parameter,
                                 const std::string& path);

// The positions in `timesteps` of the wanted values, each matching within kTimestepTolerance (an
// exact match wins; one near two stored values is refused); every position when `wanted` is empty.
// Throws ParameterError(selection_timesteps).
std::vector<int> timestep_positions(const std::vector<double>& timesteps, const std::vector<double>& wanted,
                                    const std::string& path);

// The wanted positions along a /timesteps of `count` values: a single index must be below
// `count`, a range selects the indices inside 0 .. count - 1 and must hold one; every position
// when `wanted` is empty. Throws ParameterError(selection_timestep_indices).
std::vector<int> timestep_index_positions(std::size_t count, const std::vector<IndexRange>& wanted, const std::string& path);

}  // namespace wam::analysis
