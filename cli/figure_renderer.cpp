#include "cli/figure_renderer.hpp"

#include <cstdlib>
#include <filesystem>
#include <fmt/format.h>

namespace wam::cli {
namespace {

std::string quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string env_or(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value && *value ? value : fallback;
}

}  // namespace

std::string render_report_figures(const std::string& report_dir) {
  const std::string python = env_or("WAM_PYTHON", WAM_DEFAULT_PYTHON);
  const std::string notebooks = env_or("WAM_NOTEBOOK_DIR", WAM_DEFAULT_NOTEBOOK_DIR);
  const std::string probe = quoted(python) + " -c 'import nbconvert, matplotlib, h5py, pandas' > /dev/null 2>&1";
  if (std::system(probe.c_str()) != 0)
    return fmt::format("figures: not rendered: {} with nbconvert, matplotlib, h5py and pandas is not available "
                       "(set WAM_PYTHON, or install python3-matplotlib python3-h5py python3-pandas jupyter-nbconvert)",
                       python);
  const std::filesystem::path dir(report_dir), figures = dir / "figures", executed = dir / "notebooks";
  std::filesystem::create_directories(figures);
  std::filesystem::create_directories(executed);
  std::string list;
  // basis.ipynb needs a `basis` output, which analyze does not make.
  for (const char* name : {"separability.ipynb", "pairwise.ipynb", "steerability.ipynb"}) {
    const auto path = std::filesystem::path(notebooks) / name;
    if (!std::filesystem::exists(path)) return fmt::format("figures: not rendered: {} is missing (set WAM_NOTEBOOK_DIR)", path.string());
    list += " " + quoted(path.string());
  }
  const std::string command =
      fmt::format("cd {} && WAM_REPORT_DIR={} WAM_FIGURE_DIR={} MPLBACKEND=Agg {} -m jupyter nbconvert --to notebook --execute "
                  "--output-dir {}{} > {} 2>&1",
                  quoted(dir.string()), quoted(std::filesystem::absolute(dir).string()),
                  quoted(std::filesystem::absolute(figures).string()), quoted(python),
                  quoted(std::filesystem::absolute(executed).string()), list, quoted((executed / "nbconvert.log").string()));
  if (std::system(command.c_str()) != 0)
    return fmt::format("figures: the notebooks failed; see {}", (executed / "nbconvert.log").string());
  return fmt::format("figures: rendered into {}", figures.string());
}

}  // namespace wam::cli
