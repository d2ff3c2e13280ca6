#pragma once
// The subcommand table and the shared parsing helpers of the wam-separability CLI.
#include <boost/program_options.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "wamsep/error.hpp"

namespace wam::cli {

namespace po = boost::program_options;

// A floating-point option whose help shows its default as the shortest text that reads back
// exactly ("1e-07", "0.05"; Boost would print "9.9999999999999995e-08").
po::typed_value<double>* number_value(double* value);

// Exit codes (README.md, "Exit codes").
inline constexpr int kExitOk = 0;
inline constexpr int kExitBadInput = 1;   // a file or its contents is unusable
inline constexpr int kExitUsage = 2;      // unknown option, bad option value
inline constexpr int kExitInternal = 3;   // a bug: please report
inline constexpr int kExitFigures = 4;    // analyze --figures could not render the figures: nothing written
inline constexpr int kExitCrash = 5;      // reading a file crashed or hung the child process that read it

// A bad option value that the CLI itself checks (its parsing, -o, --threads, --alpha, ...): the
// message is one line naming the option; exit 2. The values the library checks throw
// ParameterError (io/error.hpp), which main() reports the same way (cli/parameter_flags.hpp).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// analyze --figures: the Python stack is missing or a figure failed (one line naming its part and its
// log); the report folder is left as it was. Exit 4.
class FigureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Command {
  const char* name;
  const char* summary;
  int (*run)(const std::vector<std::string>& args);
  bool splits_work = false;  // under MPI every rank takes a share; otherwise rank 0 runs it alone
};

const std::vector<Command>& commands();

// Parses args against `options` (plus -h/--help), with `positional` naming the option that takes
// the remaining arguments (empty for none). Returns false if help was printed.
bool parse_options(const std::string& command, const std::string& usage, po::options_description& options,
                   const std::string& positional, const std::vector<std::string>& args, po::variables_map& values);

int run_inspect(const std::vector<std::string>& args);
int run_synth(const std::vector<std::string>& args);
int run_separability(const std::vector<std::string>& args);
int run_basis(const std::vector<std::string>& args);
int run_pairwise_command(const std::vector<std::string>& args);
int run_groups(const std::vector<std::string>& args);
int run_predict(const std::vector<std::string>& args);
int run_analyze(const std::vector<std::string>& args);
int run_lqr(const std::vector<std::string>& args);
int run_dynamics(const std::vector<std::string>& args);
int run_overlap(const std::vector<std::string>& args);

}  // namespace wam::cli
