#pragma once
// Parsing of list-valued options: "a,b,c", "0-9,12,20-29", "0,0.5,1".
#include <cstdint>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "wamsep/metric_sweep.hpp"

namespace wam::cli {

std::vector<std::string> parse_name_list(const std::string& text);
// Integers and inclusive ranges ("0-9,12": between(0, 9) and 12); throws UsageError naming `option`
// on anything else and on a range that runs backwards.
std::vector<analysis::IndexRange> parse_index_ranges(const std::string& text, const std::string& option);
std::vector<double> parse_number_list(const std::string& text, const std::string& option);

// An option holding a 64-bit seed, given in decimal: program_options alone reads "-1" as 2^64 - 1.
// Throws UsageError naming `option` on anything but digits.
boost::program_options::typed_value<std::string>* seed_value(std::uint64_t& seed, const std::string& option);

}  // namespace wam::cli
