#include "cli/command.hpp"

#include <fmt/format.h>
#include <iostream>
#include <sstream>

namespace wam::cli {

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"inspect", "validate dumps and print their structure", run_inspect},
      {"synth", "write a synthetic dump with planted ground truth", run_synth},
  };
  return table;
}

bool parse_options(const std::string& command, const std::string& usage, po::options_description& options,
                   const std::string& positional, const std::vector<std::string>& args, po::variables_map& values) {
  options.add_options()("help,h", "show this help");
  po::positional_options_description positionals;
  if (!positional.empty()) positionals.add(positional.c_str(), -1);
  try {
    po::store(po::command_line_parser(args).options(options).positional(positionals).run(), values);
    if (values.count("help")) {
      std::ostringstream text;
      text << options;
      fmt::print("usage: wam-separability {} {}\n\n{}", command, usage, text.str());
      return false;
    }
    po::notify(values);
  } catch (const po::error& error) {
    throw UsageError(fmt::format("{}: {} (see 'wam-separability {} --help')", command, error.what(), command));
  }
  return true;
}

}  // namespace wam::cli
