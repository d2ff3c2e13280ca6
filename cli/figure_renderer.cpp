#include "cli/figure_renderer.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {
namespace {

namespace fs = std::filesystem;

std::string env_or(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value && *value ? value : fallback;
}

std::string python() { return env_or("WAM_PYTHON", WAM_DEFAULT_PYTHON); }
fs::path notebook_dir() { return fs::absolute(env_or("WAM_NOTEBOOK_DIR", WAM_DEFAULT_NOTEBOOK_DIR)); }

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

std::string last_line(const std::string& text) {
  std::size_t end = text.find_last_not_of(" \t\r\n");
  if (end == std::string::npos) return "";
  const std::size_t start = text.rfind('\n', end);
  std::string line = text.substr(start == std::string::npos ? 0 : start + 1, end + 1 - (start == std::string::npos ? 0 : start + 1));
  if (line.size() > 200) line = line.substr(0, 197) + "...";
  return line;
}

// Runs a shell command and returns its wait status. Unlike std::system this leaves SIGINT and
// SIGQUIT as they are here, so Ctrl-C stops analyze.
int run_shell(const std::string& command) {
  const pid_t child = ::fork();
  if (child < 0) return -1;
  if (child == 0) {
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(child, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return status;
}

// The regular files of a folder, sorted by name.
std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code error;
  for (const auto& item : fs::directory_iterator(dir, error))
    if (item.is_regular_file()) files.push_back(item.path());
  std::sort(files.begin(), files.end());
  return files;
}

fs::path figure_script() { return notebook_dir() / kFigureScript; }

}  // namespace

std::optional<std::string> figure_stack_problem() {
  const std::string probe = io::shell_word(python()) +
                            " -c 'import importlib.util as u, sys; sys.exit(any(u.find_spec(m) is None for m in "
                            "(\"matplotlib\", \"h5py\", \"numpy\")))' > /dev/null 2>&1";
  if (std::system(probe.c_str()) != 0)
    return fmt::format("--figures: {} with matplotlib, h5py and numpy is not available (set WAM_PYTHON, or "
                       "install python3-matplotlib python3-h5py; or run without --figures)",
                       python());
  if (!fs::is_regular_file(figure_script()))
    return fmt::format("--figures: {} is missing (set WAM_NOTEBOOK_DIR to the notebooks/ folder)", figure_script().string());
  return std::nullopt;
}

FigureStaging::FigureStaging() {
  std::string pattern = (fs::temp_directory_path() / "wam-figures-XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr)
    throw InputError(fmt::format("{}: cannot create a staging folder for the figures", pattern));
  root_ = pattern;
  data_dir_ = (fs::path(root_) / "report" / "").string();
  log_path_ = (fs::path(root_) / "figures.log").string();
  fs::create_directories(fs::path(root_) / "report" / "figures");
}

FigureStaging::~FigureStaging() {
  std::error_code ignored;
  fs::remove_all(root_, ignored);
}

FigureRun render_report_figures(const FigureStaging& staging) {
  const fs::path report = staging.data_dir(), figures = report / "figures";
  FigureRun run;
  // Every path absolute and quoted: the command runs from any working directory, on any names.
  const std::string command = fmt::format("MPLBACKEND=Agg {} {} {} {} > {} 2>&1", io::shell_word(python()),
                                          io::shell_word(figure_script().string()), io::shell_word(report.string()),
                                          io::shell_word(figures.string()), io::shell_word(staging.log_path()));
  const int status = run_shell(command);
  if (status != 0) {
    const std::string text = read_file(staging.log_path());
    const std::string line = last_line(text);
    run.failure = FigureFailure{text, line.empty() ? fmt::format("no output, status {}", status) : line};
    return run;
  }
  for (const auto& path : files_in(figures)) run.files.push_back({"figures/" + path.filename().string(), read_file(path)});
  return run;
}

}  // namespace wam::cli
