#include "cli/rank_output.hpp"

namespace wam::cli {
namespace {
const analysis::WorkSplit* installed = nullptr;
}

const analysis::WorkSplit* job_split() { return installed; }
void set_job_split(const analysis::WorkSplit* split) { installed = split; }

}  // namespace wam::cli
