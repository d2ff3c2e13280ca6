#pragma once
// "did you mean ...?" for a mistyped name: the closest of the known names, if it is close.
#include <optional>
#include <string>
#include <vector>

namespace wam::cli {

// Edits (insert, delete, substitute, swap two neighbours) that turn a into b.
std::size_t edit_distance(const std::string& a, const std::string& b);

// The known name nearest to `typed`, when at most max(1, |typed| / 3) edits away; ties go to the
// first in `known`. nullopt when none is that close.
std::optional<std::string> closest_name(const std::string& typed, const std::vector<std::string>& known);

}  // namespace wam::cli
