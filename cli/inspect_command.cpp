// wam-separability inspect FILE... : structure, shapes, storage and every problem found.
#include <algorithm>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <csignal>
#include <cstdlib>
#include <map>
#include <optional>
#include <unistd.h>

#include "analysis/pairing.hpp"
#include "cli/child_process.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/option_groups.hpp"
#include "wamsep/dump_reader.hpp"
#include "io/json_writer.hpp"
#include "io/printable_text.hpp"
#include "io/read_trace.hpp"
#include "io/value_digest.hpp"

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

using Digests = std::vector<std::optional<std::uint64_t>>;  // per entry; empty without --digest

std::string digest_cell(const Digests& digests, std::size_t entry) {
  if (digests.empty()) return "";
  return digests[entry] ? io::digest_text(*digests[entry]) : "unreadable";
}

// Names come from the files: each is shown through io::printable, so a row stays one line.
// A file with a problem gets no summary (its fields would be the defaults of what could not be
// read: "D 0", no perturbations), only a line pointing at the errors.
void print_text(const io::DumpSet& dumps, const Digests& digests, const std::vector<std::string>& problems) {
  using io::printable;
  for (std::size_t f = 0; f < dumps.files().size(); ++f) {
    const auto& file = dumps.files()[f];
    const std::string named = printable(file.path) + ":";
    if (std::any_of(problems.begin(), problems.end(), [&](const std::string& p) { return p.starts_with(named); })) {
      fmt::print("{}  invalid: not summarised (the errors are on stderr)\n\n", printable(file.path));
      continue;
    }
    std::map<std::string, int> tasks_per_perturbation;
    for (const auto& entry : dumps.entries())
      if (entry.file_index == f) ++tasks_per_perturbation[entry.perturbation];
    fmt::print("{}  (format {}, {} on disk)\n", printable(file.path), file.format_version, human_bytes(file.size_on_disk));
    fmt::print("  model          {}\n  module         {}\n", printable(file.model), printable(file.module));
    fmt::print("  layers         {}: {}\n", file.layers.size(), list_text(file.layers));
    fmt::print("  timesteps      {}: {}\n", file.timesteps.size(), list_text(file.timesteps));
    fmt::print("  D              {}\n", file.dim);
    std::vector<std::string> perturbations;
    for (const auto& [name, count] : tasks_per_perturbation) perturbations.push_back(fmt::format("{} ({} tasks)", printable(name), count));
    fmt::print("  perturbations  {}\n\n", fmt::join(perturbations, ", "));
    // The last column is filters, or filters and the digest with --digest (no trailing blanks).
    auto last = [&](const std::string& filters, const std::string& digest) {
      return digests.empty() ? filters : fmt::format("{:<18} {}", filters, digest);
    };
    fmt::print("  {:<14} {:<12} {:>5} {:>5} {:>11} {:>5}  {:<8} {:<18} {}\n", "perturbation", "task", "N+", "N-", "pairs",
               "R", "dtype", "chunk", last("filters", "digest"));
    for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
      const auto& entry = dumps.entries()[i];
      if (entry.file_index != f) continue;
      const std::string filters = entry.pos.filters.empty() ? "none" : fmt::format("{}", fmt::join(entry.pos.filters, "+"));
      fmt::print("  {:<14} {:<12} {:>5} {:>5} {:>11} {:>5}  {:<8} {:<18} {}\n", printable(entry.perturbation), printable(entry.task),
                 entry.n_pos, entry.n_neg, pairing_text(entry), entry.rows_per_sample, entry.pos.dtype,
                 dims_text(entry.pos.chunk), last(filters, digest_cell(digests, i)));
    }
    fmt::print("\n");
  }
}

std::string to_json(const io::DumpSet& dumps, const Digests& digests, const std::vector<std::string>& problems,
                    const std::vector<std::string>& warnings) {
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
    for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
      const auto& entry = dumps.entries()[i];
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
          .field("has_success", !entry.pos_success.empty() || !entry.neg_success.empty());
      if (!digests.empty()) {
        json.key("values_digest");
        if (digests[i]) json.value(io::digest_text(*digests[i]));
        else json.null_value();
      }
      json.end_object();
    }
    json.end_array().end_object();
  }
  json.end_array().field("problems", problems).field("warnings", warnings).field("valid", problems.empty()).end_object();
  return std::move(json).str();
}

// First step (unless --trusted): opens and validates each file in a child process
// (cli/contained_open.hpp), so that a crash or an endless loop inside HDF5 on damaged metadata
// becomes one problem line naming the object it was reading. Returns the files whose child
// exited normally; only those are opened here.
std::vector<std::string> validate_in_children(const std::vector<std::string>& paths, double silence_limit_s,
                                              std::vector<std::string>& problems, bool& crashed) {
  std::vector<std::string> safe;
  for (const auto& path : paths) {
    const auto validation = validate_in_child(path, silence_limit_s);
    if (validation.problem.empty()) safe.push_back(path);
    else problems.push_back(validation.problem);
    crashed = crashed || validation.crashed;
  }
  return safe;
}

// inspect --deep, second step: reads every entry's values in a child process, which traces the
// entry and dataset it is on; when HDF5 crashes or hangs on a damaged file, the entry gets one
// problem line and a new child goes on with the next entry. Returns false if a child crashed or hung.
bool scan_in_children(const io::DumpSet& dumps, double silence_limit_s, std::vector<std::string>& problems,
                      Digests& digests) {
  bool crashed = false;
  for (std::size_t next = 0; next < dumps.entries().size();) {
    const ChildOutcome outcome = run_in_child(
        [&](const auto& send) {
          if (std::getenv("WAM_TEST_CRASH_IN_INSPECT_CHILD")) std::raise(SIGSEGV);  // for the tests only
          trace_reads_to_parent(send);
          for (std::size_t i = next; i < dumps.entries().size(); ++i) {
            send("#" + std::to_string(i));
            if (i == 0 && std::getenv("WAM_TEST_HANG_IN_INSPECT_CHILD")) ::pause();  // for the tests only
            for (const auto& problem : dumps.scan_values(i)) send("P" + problem);
            if (!digests.empty())
              if (auto digest = io::value_digest(dumps, i)) send("D" + io::digest_text(*digest));
          }
        },
        silence_limit_s);
    std::size_t current = next;
    std::string object = dumps.entries()[current].group_path;
    for (const auto& line : outcome.lines) {
      if (line.starts_with('#')) current = std::stoull(line.substr(1)), object = dumps.entries()[current].group_path;
      if (line.starts_with('@')) object = line.substr(1);
      if (line.starts_with('P')) problems.push_back(line.substr(1));
      if (line.starts_with('D')) digests[current] = std::stoull(line.substr(1), nullptr, 16);
    }
    if (outcome.failure.empty()) break;
    problems.push_back(child_problem(outcome, dumps.file_of(dumps.entries()[current]).path, object));
    crashed = crashed || outcome.crashed || outcome.hung;
    next = current + 1;
  }
  return !crashed;
}

}  // namespace

int run_inspect(const std::vector<std::string>& args) {
  po::options_description options("inspect options");
  InputOptions input;
  input.add_files_to(options, true);
  options.add_options()(
      "json", po::bool_switch(), "print JSON instead of a table")(
      "structure-only", po::bool_switch(), "check structure and shapes only, do not read every value")(
      "deep", po::bool_switch(), "also read every value in child processes: a crash becomes one error line (exit 5)")(
      "digest", po::bool_switch(), "print a digest of each task's values as read (equal digests: the same numbers)");
  input.add_containment_to(options);
  const ContainmentOptions& containment = input.containment;
  po::variables_map values;
  if (!parse_options("inspect", "FILE... [--json] [--structure-only] [--deep] [--trusted] [--timeout S] [--digest]", options,
                     "files", args, values))
    return kExitOk;
  const bool deep = values["deep"].as<bool>(), read_values = !values["structure-only"].as<bool>();
  std::vector<std::string> problems;
  bool crashed = false;
  std::vector<std::string> paths = input.files;
  containment.check();
  if (deep && containment.trusted) throw UsageError("--trusted: --deep reads in child processes; give one or the other");
  if (!containment.trusted) paths = validate_in_children(paths, containment.timeout_s, problems, crashed);
  const auto dumps = io::DumpSet::open_collecting(paths, problems);
  Digests digests(read_values && values["digest"].as<bool>() ? dumps.entries().size() : 0);
  if (read_values && deep) crashed = !scan_in_children(dumps, containment.values_timeout_s(), problems, digests) || crashed;
  if (read_values && !deep)
    for (std::size_t i = 0; i < dumps.entries().size(); ++i) {
      auto found = dumps.scan_values(i);
      problems.insert(problems.end(), found.begin(), found.end());
      if (!digests.empty()) digests[i] = io::value_digest(dumps, i);
    }
  // Layout advice is for dumps that are valid: a refused one is fixed first.
  const auto warnings = problems.empty() ? dumps.layout_warnings() : std::vector<std::string>{};
  if (values["json"].as<bool>()) {
    fmt::print("{}", to_json(dumps, digests, problems, warnings));
  } else {
    print_text(dumps, digests, problems);
    if (problems.empty())
      fmt::print("valid: {} file{}, {} task entries, {}\n", dumps.files().size(), dumps.files().size() == 1 ? "" : "s",
                 dumps.entries().size(),
                 warnings.empty() ? "no problems found"
                                  : fmt::format("{} warning{} on stderr (a layout data/FORMAT.md advises against)",
                                                warnings.size(), warnings.size() == 1 ? "" : "s"));
  }
  for (const auto& warning : warnings) fmt::print(stderr, "wam-separability: warning: {}\n", warning);
  for (const auto& problem : problems) fmt::print(stderr, "wam-separability: error: {}\n", problem);
  if (problems.size() > 1 && !values["json"].as<bool>())
    fmt::print(stderr, "wam-separability: {} problem{} found\n", problems.size(), problems.size() == 1 ? "" : "s");
  return crashed ? kExitCrash : problems.empty() ? kExitOk : kExitBadInput;
}

}  // namespace wam::cli
