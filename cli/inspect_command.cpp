// wam-separability inspect FILE... : structure, shapes, storage and every problem found.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <csignal>
#include <cstdlib>
#include <map>
#include <sys/wait.h>
#include <unistd.h>

#include "analysis/pairing.hpp"
#include "cli/command.hpp"
#include "io/dump_reader.hpp"
#include "io/json_writer.hpp"

namespace wam::cli {
namespace {

std::string human_bytes(std::uint64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double value = static_cast<double>(bytes);
  int unit = 0;
  while (value >= 1024 && unit < 4) value /= 1024, ++unit;
  return unit == 0 ? fmt::format("{} B", bytes) : fmt::format("{:.1f} {}", value, units[unit]);
}

std::string dims_text(const std::vector<std::uint64_t>& dims) {
  return dims.empty() ? "contiguous" : fmt::format("[{}]", fmt::join(dims, ","));
}

// The rule of analysis::contrast_pairs, in the words of the inspect table.
std::string pairing_text(const io::TaskEntry& entry) {
  switch (analysis::contrast_pairs(entry).rule) {
    case analysis::PairingRule::explicit_pairs: return fmt::format("{} explicit", entry.pairs.size());
    case analysis::PairingRule::by_index: return "by index";
    case analysis::PairingRule::cyclic: return "cyclic";
  }
  return "?";
}

std::string list_text(const auto& values, std::size_t limit = 12) {
  if (values.size() <= limit) return fmt::format("{}", fmt::join(values, " "));
  return fmt::format("{} ... {}", fmt::join(values.begin(), values.begin() + limit / 2, " "),
                     fmt::join(values.end() - limit / 2, values.end(), " "));
}

void print_text(const io::DumpSet& dumps) {
  for (std::size_t f = 0; f < dumps.files().size(); ++f) {
    const auto& file = dumps.files()[f];
    std::map<std::string, int> tasks_per_perturbation;
    for (const auto& entry : dumps.entries())
      if (entry.file_index == f) ++tasks_per_perturbation[entry.perturbation];
    fmt::print("{}  (format {}, {} on disk)\n", file.path, file.format_version, human_bytes(file.size_on_disk));
    fmt::print("  model          {}\n  module         {}\n", file.model, file.module);
    fmt::print("  layers         {}: {}\n", file.layers.size(), list_text(file.layers));
    fmt::print("  timesteps      {}: {}\n", file.timesteps.size(), list_text(file.timesteps));
    fmt::print("  D              {}\n", file.dim);
    std::vector<std::string> perturbations;
    for (const auto& [name, count] : tasks_per_perturbation) perturbations.push_back(fmt::format("{} ({} tasks)", name, count));
    fmt::print("  perturbations  {}\n\n", fmt::join(perturbations, ", "));
    fmt::print("  {:<14} {:<12} {:>5} {:>5} {:>11} {:>5}  {:<8} {:<18} {}\n", "perturbation", "task", "N+", "N-", "pairs",
               "R", "dtype", "chunk", "filters");
    for (const auto& entry : dumps.entries()) {
      if (entry.file_index != f) continue;
      fmt::print("  {:<14} {:<12} {:>5} {:>5} {:>11} {:>5}  {:<8} {:<18} {}\n", entry.perturbation, entry.task,
                 entry.n_pos, entry.n_neg, pairing_text(entry), entry.rows_per_sample, entry.pos.dtype,
                 dims_text(entry.pos.chunk), entry.pos.filters.empty() ? "none" : fmt::format("{}", fmt::join(entry.pos.filters, "+")));
    }
    fmt::print("\n");
  }
}

std::string to_json(const io::DumpSet& dumps, const std::vector<std::string>& problems) {
  io::JsonWriter json;
  json.begin_object().key("files").begin_array();
  for (std::size_t f = 0; f < dumps.files().size(); ++f) {
    const auto& file = dumps.files()[f];
    json.begin_object()
        .field("path", file.path)
        .field("format_version", file.format_version)
        .field("model", file.model)
        .field("module", file.module)
        .field("layers", file.layers)
        .field("timesteps", file.timesteps)
        .field("dim", file.dim)
        .field("size_on_disk", file.size_on_disk);
    json.key("tasks").begin_array();
    for (const auto& entry : dumps.entries()) {
      if (entry.file_index != f) continue;
      json.begin_object()
          .field("perturbation", entry.perturbation)
          .field("task", entry.task)
          .field("group", entry.group_path)
          .field("n_pos", entry.n_pos)
          .field("n_neg", entry.n_neg)
          .field("pairing", pairing_text(entry))
          .field("rows_per_sample", entry.rows_per_sample)
          .field("dtype", entry.pos.dtype)
          .field("chunk", entry.pos.chunk)
          .field("filters", entry.pos.filters)
          .field("storage_bytes", entry.pos.storage_bytes + entry.neg.storage_bytes)
          .field("has_success", !entry.pos_success.empty() || !entry.neg_success.empty())
          .end_object();
    }
    json.end_array().end_object();
  }
  json.end_array().field("problems", problems).field("valid", problems.empty()).end_object();
  return json.str();
}

// Reads an entry's values in a forked child, so that a crash inside the HDF5 library (a damaged
// file) becomes one problem line instead of killing inspect. Returns false if the child crashed.
bool scan_in_child(const io::DumpSet& dumps, std::size_t entry, std::vector<std::string>& problems) {
  int channel[2];
  if (::pipe(channel) != 0) {
    auto found = dumps.scan_values(entry);
    problems.insert(problems.end(), found.begin(), found.end());
    return true;
  }
  std::fflush(nullptr);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(channel[0]);
    if (std::getenv("WAM_TEST_CRASH_IN_INSPECT_CHILD")) std::raise(SIGSEGV);  // for the tests only
    std::string text;
    for (const auto& problem : dumps.scan_values(entry)) text += problem + "\n";
    for (std::size_t done = 0; done < text.size();) {
      const ssize_t n = ::write(channel[1], text.data() + done, text.size() - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    ::_exit(0);
  }
  ::close(channel[1]);
  std::string text;
  char buffer[4096];
  for (ssize_t n; child > 0 && (n = ::read(channel[0], buffer, sizeof buffer)) > 0;) text.append(buffer, n);
  ::close(channel[0]);
  int status = 0;
  const auto& e = dumps.entries()[entry];
  if (child < 0 || ::waitpid(child, &status, 0) != child || !WIFEXITED(status)) {
    problems.push_back(fmt::format("crashed while reading {}:{} ({})", dumps.file_of(e).path, e.group_path,
                                   child < 0 ? "cannot fork" : WIFSIGNALED(status) ? fmt::format("signal {}", WTERMSIG(status)) : "no exit status"));
    return false;
  }
  for (std::size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos; start = end + 1)
    problems.push_back(text.substr(start, end - start));
  return true;
}

}  // namespace

int run_inspect(const std::vector<std::string>& args) {
  po::options_description options("inspect options");
  options.add_options()("files", po::value<std::vector<std::string>>()->required(), "dump files (.h5)")(
      "json", po::bool_switch(), "print JSON instead of a table")(
      "structure-only", po::bool_switch(), "check structure and shapes only, do not read every value")(
      "deep", po::bool_switch(), "read every value in a child process per task: a crash becomes one error line (exit 5)");
  po::variables_map values;
  if (!parse_options("inspect", "FILE... [--json] [--structure-only]", options, "files", args, values)) return kExitOk;
  std::vector<std::string> problems;
  const auto dumps = io::DumpSet::open_collecting(values["files"].as<std::vector<std::string>>(), problems);
  bool crashed = false;
  if (!values["structure-only"].as<bool>())
    for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
      if (values["deep"].as<bool>()) {
        crashed = !scan_in_child(dumps, i, problems) || crashed;
        continue;
      }
      auto found = dumps.scan_values(i);
      problems.insert(problems.end(), found.begin(), found.end());
    }
  if (values["json"].as<bool>()) {
    fmt::print("{}", to_json(dumps, problems));
  } else {
    print_text(dumps);
    if (problems.empty())
      fmt::print("valid: {} file{}, {} task entries, no problems found\n", dumps.files().size(),
                 dumps.files().size() == 1 ? "" : "s", dumps.entries().size());
  }
  for (const auto& problem : problems) fmt::print(stderr, "wam-separability: error: {}\n", problem);
  if (!problems.empty() && !values["json"].as<bool>())
    fmt::print(stderr, "wam-separability: {} problem{} found\n", problems.size(), problems.size() == 1 ? "" : "s");
  return crashed ? kExitCrash : problems.empty() ? kExitOk : kExitBadInput;
}

}  // namespace wam::cli
