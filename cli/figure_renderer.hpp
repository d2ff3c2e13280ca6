#pragma once
// `analyze --figures`: runs the notebooks in notebooks/ headless, one at a time, on a copy of a
// report's files in a staging folder, so that a failing notebook is named and nothing of the
// report is written unless every figure rendered (README.md, "Notebooks").
#include <optional>
#include <string>
#include <vector>

namespace wam::cli {

// The notebooks analyze runs, in order (basis.ipynb needs a `basis` output, which analyze does not make).
const std::vector<std::string>& report_notebooks();

// Why figures cannot be rendered here: one line naming the Python (WAM_PYTHON) that lacks
// nbconvert, matplotlib, h5py or pandas, or the notebook missing from WAM_NOTEBOOK_DIR; nullopt
// when they can. Cheap enough to ask before a sweep.
std::optional<std::string> figure_stack_problem();

// A staging folder for one rendering (under TMPDIR), removed with the object.
class FigureStaging {
 public:
  FigureStaging();
  FigureStaging(const FigureStaging&) = delete;
  FigureStaging& operator=(const FigureStaging&) = delete;
  ~FigureStaging();
  const std::string& data_dir() const { return data_dir_; }  // where the report's files go first (ends in '/')
  const std::string& executed_dir() const { return executed_dir_; }  // executed notebooks and their logs

 private:
  std::string root_, data_dir_, executed_dir_;
};

struct RenderedFile {
  std::string name;   // relative to the report folder: figures/x.png, notebooks/x.ipynb
  std::string bytes;
};
struct FigureFailure {
  std::string notebook;  // e.g. pairwise.ipynb
  std::string log;       // its nbconvert output
  std::string last_line; // the log's last non-empty line (the exception, usually)
};

// Runs every notebook of report_notebooks() on staging.data_dir(); on success returns the figures
// (figures/*, sorted by name) and the executed notebooks (notebooks/*.ipynb); on the first
// notebook that fails, returns its failure and runs no further one.
struct FigureRun {
  std::vector<RenderedFile> files;
  std::optional<FigureFailure> failure;
};
FigureRun render_report_figures(const FigureStaging& staging);

}  // namespace wam::cli
