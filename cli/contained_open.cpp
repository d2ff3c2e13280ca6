#include "cli/contained_open.hpp"

#include <csignal>
#include <cstdlib>
#include <fmt/format.h>

#include "cli/child_process.hpp"
#include "cli/rank_inputs.hpp"
#include "wamsep/error.hpp"
#include "io/hdf5_walk.hpp"
#include "io/read_trace.hpp"

namespace wam::cli {
namespace {

void send_trace(const std::string&, const std::string& object, void* send) {
  (*static_cast<const std::function<void(const std::string&)>*>(send))("@" + object);
}

}  // namespace

void trace_reads_to_parent(const std::function<void(const std::string&)>& send) {
  io::set_read_tracer(send_trace, const_cast<void*>(static_cast<const void*>(&send)));
}

void ContainmentOptions::add_to(po::options_description& options) {
  options.add_options()("trusted", po::bool_switch(&trusted),
                        "skip the validation of each dump in a child process (for files you made: saves a fork and an "
                        "open per file; a crafted file can then crash or hang this process)")(
      "timeout", po::value<double>()->value_name("S")->notifier([this](double seconds) {
        timeout_s = seconds;
        timeout_given = true;
      }),
      "stop a child process reading a dump that makes no progress for this many seconds (a hang; exit 5); "
      "default 5 for the validation, 60 for inspect --deep's value reads");
}

void ContainmentOptions::check() const {
  if (!(timeout_s > 0) || timeout_s > 1e6)
    throw UsageError(fmt::format("--timeout: expected a positive number of seconds (at most 1e6), got {}", timeout_s));
}

std::string child_problem(const ChildOutcome& outcome, const std::string& file, const std::string& object) {
  if (outcome.crashed) return fmt::format("crashed while reading {}:{} ({})", file, object, outcome.failure);
  if (outcome.hung) return fmt::format("hung while reading {}:{} ({})", file, object, outcome.failure);
  return fmt::format("{}: {}: cannot be read in a child process ({})", file, object, outcome.failure);
}

namespace {

// `read` in a child that traces its objects; the outcome as one line naming the last object.
ChildValidation read_in_child(const std::string& path, double silence_limit_s, const std::function<void()>& read) {
  const ChildOutcome outcome = run_in_child(
      [&](const auto& send) {
        if (std::getenv("WAM_TEST_CRASH_IN_VALIDATION_CHILD")) std::raise(SIGSEGV);  // for the tests only
        trace_reads_to_parent(send);
        read();
      },
      silence_limit_s);
  std::string object = "/";
  for (const auto& line : outcome.lines)
    if (line.starts_with('@')) object = line.substr(1);
  if (outcome.failure.empty()) return {};
  return {child_problem(outcome, path, object), outcome.crashed || outcome.hung, outcome.started};
}

}  // namespace

ChildValidation validate_in_child(const std::string& path, double silence_limit_s) {
  return read_in_child(path, silence_limit_s, [&] {
    std::vector<std::string> ignored;
    io::DumpSet::open_collecting({path}, ignored);
  });
}

void validate_result_files(const std::vector<std::string>& paths, const std::string& expected,
                           const ContainmentOptions& containment) {
  if (containment.trusted) return;
  for (const auto& path : paths) {
    const auto validation = read_in_child(path, containment.timeout_s, [&] { io::read_every_object(path, expected); });
    if (validation.crashed) throw ContainedCrash(validation.problem);
    if (!validation.ran) throw InputError(validation.problem + "; --trusted opens it without a child");
  }
}

io::DumpSet open_dumps(const std::vector<std::string>& paths, const ContainmentOptions& containment) {
  if (!containment.trusted)
    for (const auto& path : paths) {
      const auto validation = validate_in_child(path, containment.timeout_s);
      if (validation.crashed) throw ContainedCrash(validation.problem);
      if (!validation.ran) throw InputError(validation.problem + "; --trusted opens it without a child");
    }
  auto dumps = io::DumpSet::open(paths);
  check_inputs_agree_across_ranks(dumps);  // under MPI: every rank sees the same files
  return dumps;
}

}  // namespace wam::cli
