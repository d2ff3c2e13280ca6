#pragma once
// `analyze --figures`: draws the report's figures with notebooks/report_figures.py (the drawing code
// of the notebooks) in one Python process, matplotlib Agg and no notebook kernel, from a copy of a
// report's files in a staging folder, so that nothing of the report is written unless every figure
// rendered (notebooks/README.md).
#include <optional>
#include <string>
#include <vector>

namespace wam::cli {

// The script analyze runs, in WAM_NOTEBOOK_DIR (default the source tree's notebooks/).
inline constexpr const char* kFigureScript = "report_figures.py";

// Why figures cannot be rendered here: one line naming the Python (WAM_PYTHON) that lacks
// matplotlib, h5py or numpy, or the script missing from WAM_NOTEBOOK_DIR; nullopt when they can.
// Cheap enough to ask before a sweep (the modules are looked up, not imported).
std::optional<std::string> figure_stack_problem();

// A staging folder for one rendering (under TMPDIR), removed with the object.
class FigureStaging {
 public:
  FigureStaging();
  FigureStaging(const FigureStaging&) = delete;
  FigureStaging& operator=(const FigureStaging&) = delete;
  ~FigureStaging();
  const std::string& data_dir() const { return data_dir_; }  // where the report's files go first (ends in '/')
  const std::string& log_path() const { return log_path_; }  // the script's output

 private:
  std::string root_, data_dir_, log_path_;
};

struct RenderedFile {
  std::string name;   // relative to the report folder: figures/x.png
  std::string bytes;
};
struct FigureFailure {
  std::string log;        // the script's output
  std::string last_line;  // its last non-empty line: "PART: ExceptionType: message" (e.g. "pairwise: RuntimeError: ...")
};

// Runs the script on staging.data_dir(); on success returns the figures (figures/*, sorted by
// name); when it fails, returns its failure and no file.
struct FigureRun {
  std::vector<RenderedFile> files;
  std::optional<FigureFailure> failure;
};
FigureRun render_report_figures(const FigureStaging& staging);

}  // namespace wam::cli
