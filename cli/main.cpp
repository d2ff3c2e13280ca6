// wam-separability: linear separability, task grouping and steering bases for WAM activation dumps.
#include <malloc.h>
#include <fmt/format.h>
#include <iostream>
#include <string>
#include <vector>

#include "cli/command.hpp"
#include "cli/contained_open.hpp"
#include "cli/name_suggestion.hpp"
#include "cli/parameter_flags.hpp"
#include "wamsep/error.hpp"

namespace {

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
  const std::vector<std::string> all(argv + 1, argv + argc);
  if (all.empty() || all[0] == "-h" || all[0] == "--help" || all[0] == "help") {
    // No command is a usage error: the usage goes to stderr, as every usage error's message does.
    print_usage(all.empty() ? stderr : stdout);
    return all.empty() ? wam::cli::kExitUsage : wam::cli::kExitOk;
  }
  if (all[0] == "--version") {
    fmt::print("wam-separability 0.1.0\n");
    return wam::cli::kExitOk;
  }
  for (const auto& command : wam::cli::commands()) {
    if (all[0] != command.name) continue;
    try {
      return command.run(std::vector<std::string>(all.begin() + 1, all.end()));
    } catch (const wam::cli::UsageError& error) {
      fmt::print(stderr, "wam-separability: error: {}\n", error.what());
      return wam::cli::kExitUsage;
    } catch (const wam::ParameterError& error) {  // a bad value of an option the library checks
      fmt::print(stderr, "wam-separability: error: {}\n", wam::cli::usage_message(error));
      return wam::cli::kExitUsage;
    } catch (const wam::cli::FigureError& error) {
      fmt::print(stderr, "wam-separability: error: {}\n", error.what());
      return wam::cli::kExitFigures;
    } catch (const wam::cli::ContainedCrash& error) {
      fmt::print(stderr, "wam-separability: error: {}\n", error.what());
      return wam::cli::kExitCrash;
    } catch (const wam::InputError& error) {
      fmt::print(stderr, "wam-separability: error: {}\n", error.what());
      return wam::cli::kExitBadInput;
    } catch (const std::bad_alloc&) {
      fmt::print(stderr, "wam-separability: error: out of memory\n");
      return wam::cli::kExitBadInput;
    } catch (const std::exception& error) {
      fmt::print(stderr, "wam-separability: internal error: {} (please report)\n", error.what());
      return wam::cli::kExitInternal;
    }
  }
  std::vector<std::string> names;
  for (const auto& command : wam::cli::commands()) names.push_back(command.name);
  const auto suggestion = wam::cli::closest_name(all[0], names);
  fmt::print(stderr, "wam-separability: error: unknown command '{}'{} (see 'wam-separability --help')\n", all[0],
             suggestion ? fmt::format("; did you mean '{}'?", *suggestion) : std::string());
  return wam::cli::kExitUsage;
}
