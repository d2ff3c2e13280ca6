#include "analysis/axis_selection.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

namespace wam::analysis {
namespace {

void add_once(std::vector<int>& positions, int position) {
  if (std::find(positions.begin(), positions.end(), position) == positions.end()) positions.push_back(position);
}

std::vector<int> every_position(std::size_t count) {
  std::vector<int> positions(count);
  for (std::size_t i = 0; i < count; ++i) positions[i] = static_cast<int>(i);
  return positions;
}

std::string range_text(const IndexRange& range) { return fmt::format("{}-{}", range.first, range.last); }

void refuse_backwards(const IndexRange& range, Parameter parameter) {
  if (range.last < range.first) throw ParameterError(parameter, fmt::format("range {} runs backwards", range_text(range)));
}

// Layers match exactly. A timestep matches within a relative 1e-6: dumps often store float32
// timesteps widened to float64 (0.0292 as 0.029200000688433647), which no one types to the last
// digit; float32 rounding is below 6e-8 of the value.
bool near(double stored, double wanted) {
  return std::abs(stored - wanted) <= kTimestepTolerance * std::max({std::abs(stored), std::abs(wanted), 1e-300});
}

}  // namespace

std::vector<int> layer_positions(const std::vector<int>& layers, const std::vector<IndexRange>& wanted, Parameter parameter,
                                 const std::string& path) {
  if (wanted.empty()) return every_position(layers.size());
  std::vector<int> positions;
  for (const auto& range : wanted) {
    refuse_backwards(range, parameter);
    if (!range.is_range()) {
      const auto it = std::find(layers.begin(), layers.end(), range.first);
      if (it == layers.end())
        throw ParameterError(parameter, fmt::format("layer {} is not in /layers of {} (it holds {})", range.first, path, fmt::join(layers, ", ")));
      add_once(positions, static_cast<int>(it - layers.begin()));
      continue;
    }
    bool found = false;
    for (std::size_t i = 0; i < layers.size(); ++i)
      if (layers[i] >= range.first && layers[i] <= range.last) add_once(positions, static_cast<int>(i)), found = true;
    if (!found)
      throw ParameterError(parameter, fmt::format("the range {} holds no layer of /layers of {} (it holds {})", range_text(range),
                                                  path, fmt::join(layers, ", ")));
  }
  return positions;
}

std::vector<int> timestep_positions(const std::vector<double>& timesteps, const std::vector<double>& wanted,
                                    const std::string& path) {
  if (wanted.empty()) return every_position(timesteps.size());
  std::vector<int> positions;
  const auto parameter = Parameter::selection_timesteps;
  for (double value : wanted) {
    const auto matches = [&](double stored) { return near(stored, value); };
    auto it = std::find(timesteps.begin(), timesteps.end(), value);  // an exact match wins
    if (it == timesteps.end()) it = std::find_if(timesteps.begin(), timesteps.end(), matches);
    if (it == timesteps.end())
      throw ParameterError(parameter, fmt::format("{} is not in /timesteps of {} (it holds {})", value, path, fmt::join(timesteps, ", ")));
    if (*it != value && std::find_if(it + 1, timesteps.end(), matches) != timesteps.end())
      throw ParameterError(parameter, fmt::format("{} matches more than one value of /timesteps of {} (it holds {}); give it to more digits",
                                                  value, path, fmt::join(timesteps, ", ")));
    add_once(positions, static_cast<int>(it - timesteps.begin()));
  }
  return positions;
}

std::vector<int> timestep_index_positions(std::size_t count, const std::vector<IndexRange>& wanted, const std::string& path) {
  if (wanted.empty()) return every_position(count);
  std::vector<int> positions;
  const auto parameter = Parameter::selection_timestep_indices;
  const auto held = [&] {
    return count == 1 ? fmt::format("/timesteps of {} holds 1 value (index 0)", path)
                      : fmt::format("/timesteps of {} holds {} values (indices 0 to {})", path, count, count - 1);
  };
  const auto last = static_cast<long long>(count) - 1;
  for (const auto& range : wanted) {
    refuse_backwards(range, parameter);
    if (!range.is_range()) {
      if (range.first < 0 || range.first > last) throw ParameterError(parameter, fmt::format("no index {}: {}", range.first, held()));
      add_once(positions, range.first);
      continue;
    }
    if (range.last < 0 || range.first > last) throw ParameterError(parameter, fmt::format("the range {} holds no index: {}", range_text(range), held()));
    for (long long i = std::max(0, range.first); i <= std::min<long long>(range.last, last); ++i) add_once(positions, static_cast<int>(i));
  }
  return positions;
}

}  // namespace wam::analysis
