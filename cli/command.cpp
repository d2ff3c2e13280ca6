#include "cli/command.hpp"

#include "cli/deprecated_options.hpp"
#include "io/result_table.hpp"

#include <fmt/format.h>
#include <iostream>
#include <sstream>

namespace wam::cli {

po::typed_value<double>* number_value(double* value) {
  return po::value(value)->default_value(*value, io::format_number(*value));
}

const std::vector<Command>& commands() {
  static const std::vector<Command> table = {
      {"inspect", "validate dumps and print their structure", run_inspect},
      {"synth", "write a synthetic dump with planted ground truth", run_synth},
      {"separability", "hinge-loss separability per task x layer x timestep", run_separability, true},
      {"basis", "rank-k steering subspace bases (streaming randomized SVD)", run_basis, true},
      {"pairwise", "separability of every task pair pooled together", run_pairwise_command, true},
      {"groups", "task groups sharing a representation, with a source task each", run_groups, true},
      {"predict", "steerability per task group; hinge loss vs steering gain", run_predict, true},
      {"analyze", "separability, pairwise, groups and predict in one report folder", run_analyze, true},
      {"dynamics", "WA-LQR latent maps between layers by least squares from a dump and a basis file", run_dynamics},
      {"lqr", "WA-LQR gains per timestep, action chunk and block from a basis and a dynamics file", run_lqr},
      {"overlap", "overlap of the latent maps' top singular subspaces across inputs or tasks (Fig. 6b)", run_overlap},
  };
  return table;
}

bool parse_options(const std::string& command, const std::string& usage, po::options_description& options,
                   const std::string& positional, const std::vector<std::string>& args, po::variables_map& values) {
  options.add_options()("help,h", "show this help");
  po::positional_options_description positionals;
  if (!positional.empty()) positionals.add(positional.c_str(), -1);
  try {
    po::store(po::command_line_parser(replace_renamed_options(command, args)).options(options).positional(positionals).run(), values);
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
