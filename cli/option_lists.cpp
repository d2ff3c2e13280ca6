#include "cli/option_lists.hpp"

#include <fmt/format.h>
#include <sstream>

#include "cli/command.hpp"

namespace wam::cli {

std::vector<std::string> parse_name_list(const std::string& text) {
  std::vector<std::string> names;
  std::stringstream stream(text);
  for (std::string name; std::getline(stream, name, ',');)
    if (!name.empty()) names.push_back(name);
  return names;
}

namespace {
template <typename T>
T parse_whole(const std::string& text, const std::string& option) {
  std::size_t used = 0;
  T value{};
  try {
    if constexpr (std::is_same_v<T, int>) value = std::stoi(text, &used);
    else value = std::stod(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != text.size())
    throw UsageError(fmt::format("{}: '{}' is not a {}", option, text, std::is_same_v<T, int> ? "whole number" : "number"));
  return value;
}
}  // namespace

std::vector<analysis::IndexRange> parse_index_ranges(const std::string& text, const std::string& option) {
  std::vector<analysis::IndexRange> ranges;
  for (const auto& item : parse_name_list(text)) {
    const auto dash = item.find('-', 1);
    if (dash == std::string::npos) {
      ranges.emplace_back(parse_whole<int>(item, option));
      continue;
    }
    const int first = parse_whole<int>(item.substr(0, dash), option), last = parse_whole<int>(item.substr(dash + 1), option);
    if (last < first) throw UsageError(fmt::format("{}: range '{}' runs backwards", option, item));
    ranges.push_back(analysis::IndexRange::between(first, last));
  }
  return ranges;
}

boost::program_options::typed_value<std::string>* seed_value(std::uint64_t& seed, const std::string& option) {
  return boost::program_options::value<std::string>()->default_value(std::to_string(seed))->notifier([&seed, option](const std::string& text) {
    std::size_t used = 0;
    try {
      if (!text.empty() && text.find_first_not_of("0123456789") == std::string::npos) seed = std::stoull(text, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != text.size())
      throw UsageError(fmt::format("{}: '{}' is not a seed; expected a whole number from 0 to 2^64 - 1", option, text));
  });
}

std::vector<double> parse_number_list(const std::string& text, const std::string& option) {
  std::vector<double> values;
  for (const auto& item : parse_name_list(text)) values.push_back(parse_whole<double>(item, option));
  return values;
}

}  // namespace wam::cli
