#pragma once
// predict / analyze --reach FILE: the open-loop reach of proposed steers measured on the model
// (wamsep.write_reach_table's CSV), for analysis::join_reach.
#include <string>
#include <vector>

#include "analysis/reach_verdicts.hpp"

namespace wam::cli {

// Throws InputError "FILE: line N: ..." naming the column for a missing column, a value that is not
// a number in its range, an interval that does not hold its value, or a steer measured twice.
std::vector<analysis::ReachMeasure> read_reach(const std::string& path);

}  // namespace wam::cli
