#pragma once
// `analyze --figures`: runs the notebooks in notebooks/ headless on a report folder, when a
// Python with nbconvert and matplotlib is available, and says clearly when it is not.
#include <string>

namespace wam::cli {

// Returns a one-line status for the report ("figures: ..."); never throws for a missing Python.
std::string render_report_figures(const std::string& report_dir);

}  // namespace wam::cli
