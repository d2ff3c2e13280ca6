// wam-separability: linear separability, task grouping and steering bases for WAM activation dumps.
#include <malloc.h>
#include <fmt/format.h>
#include <iostream>
#include <string>
#include <vector>

#include "wamsep/version.hpp"
#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/name_suggestion.hpp"
#include "cli/parameter_flags.hpp"
#include "cli/rank_output.hpp"
#include "wamsep/error.hpp"
#ifdef WAM_MPI
#include "parallel/mpi_job.hpp"
#endif

namespace {

#ifdef WAM_MPI
const wam::parallel::MpiJob* mpi_job = nullptr;
#endif

// A failed command's one line and exit code; under MPI the line names a failing rank and the whole
// job ends (parallel/mpi_job.hpp).
int failure(int code, const std::string& line) {
#ifdef WAM_MPI
  if (mpi_job) mpi_job->fail(code, line);
#endif
  fmt::print(stderr, "{}\n", line);
  return code;
}

void print_usage(std::FILE* stream) {
  fmt::print(stream, "usage: wam-separability <command> [options]   ('<command> --help' for its options)\n\ncommands:\n");
  for (const auto& command : wam::cli::commands()) fmt::print(stream, "  {:<14}{}\n", command.name, command.summary);
}

}  // namespace

int main(int argc, char** argv) {
  // Keep freed memory in the heap for reuse instead of returning it to the kernel: on the target
  // machines each fresh page costs ~15 us to touch, and the sweeps and writers allocate and free
  // buffers of a few MB per phase.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
#ifdef WAM_MPI
  wam::parallel::MpiJob job(&argc, &argv);
  mpi_job = &job;
  wam::cli::set_job_split(&job);
#endif
  const std::vector<std::string> all(argv + 1, argv + argc);
  if (all.empty() || all[0] == "-h" || all[0] == "--help" || all[0] == "help") {
    // No command is a usage error: the usage goes to stderr, as every usage error's message does.
    print_usage(all.empty() ? stderr : stdout);
    return all.empty() ? wam::cli::kExitUsage : wam::cli::kExitOk;
  }
  if (all[0] == "--version") {
    fmt::print("{}\n", wam::kToolVersion);
    return wam::cli::kExitOk;
  }
  for (const auto& command : wam::cli::commands()) {
    if (all[0] != command.name) continue;
#ifdef WAM_MPI
    // A command that splits no work runs on rank 0 alone (the others would write the same files).
    if (job.rank() > 0 && !command.splits_work) return wam::cli::kExitOk;
#endif
    try {
      return command.run(std::vector<std::string>(all.begin() + 1, all.end()));
    } catch (const wam::cli::UsageError& error) {
      return failure(wam::cli::kExitUsage, fmt::format("wam-separability: error: {}", error.what()));
    } catch (const wam::ParameterError& error) {  // a bad value of an option the library checks
      return failure(wam::cli::kExitUsage, fmt::format("wam-separability: error: {}", wam::cli::usage_message(error)));
    } catch (const wam::cli::FigureError& error) {
      return failure(wam::cli::kExitFigures, fmt::format("wam-separability: error: {}", error.what()));
    } catch (const wam::cli::ContainedCrash& error) {
      return failure(wam::cli::kExitCrash, fmt::format("wam-separability: error: {}", error.what()));
    } catch (const wam::InputError& error) {
      return failure(wam::cli::kExitBadInput, fmt::format("wam-separability: error: {}", error.what()));
    } catch (const std::bad_alloc&) {
      return failure(wam::cli::kExitBadInput, "wam-separability: error: out of memory");
    } catch (const std::exception& error) {
      return failure(wam::cli::kExitInternal, fmt::format("wam-separability: internal error: {} (please report)", error.what()));
    }
  }
  std::vector<std::string> names;
  for (const auto& command : wam::cli::commands()) names.push_back(command.name);
  const auto suggestion = wam::cli::closest_name(all[0], names);
  fmt::print(stderr, "wam-separability: error: unknown command '{}'{} (see 'wam-separability --help')\n", all[0],
             suggestion ? fmt::format("; did you mean '{}'?", *suggestion) : std::string());
  return wam::cli::kExitUsage;
}
