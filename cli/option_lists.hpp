#pragma once
// Parsing of list-valued options: "a,b,c", "0-9,12,20-29", "0,0.5,1".
#include <string>
#include <vector>

namespace wam::cli {

std::vector<std::string> parse_name_list(const std::string& text);
// Integers and inclusive ranges; throws UsageError naming `option`.
std::vector<int> parse_index_list(const std::string& text, const std::string& option);
std::vector<double> parse_number_list(const std::string& text, const std::string& option);

}  // namespace wam::cli
