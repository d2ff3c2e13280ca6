#pragma once
// Opening dumps from elsewhere: HDF5 1.10 does not defend itself against crafted metadata (it can
// crash or loop inside H5Dopen2, H5Aread, H5Aexists, ...), so each file is first opened and
// validated in a child process (cli/child_process.hpp) that reports which object it is on; only a
// file whose child finished is opened in this process. --trusted skips the child.
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/child_process.hpp"
#include "cli/command.hpp"
#include "wamsep/dump_reader.hpp"

namespace wam::cli {

// A crash or hang of HDF5 contained in a child process: exit 5 (README, "Exit codes").
class ContainedCrash : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ContainmentOptions {
  bool trusted = false;
  // A validating child silent this long is stopped: a hang. Validation reads metadata only, each
  // object in milliseconds, so a few seconds without progress is HDF5 looping on crafted input.
  static constexpr double kDefaultTimeoutS = 5;
  // inspect --deep's children read every value of a task, seconds per object on a cold disk.
  static constexpr double kDefaultValuesTimeoutS = 60;
  double timeout_s = kDefaultTimeoutS;
  bool timeout_given = false;  // --timeout on the command line

  // The silence limit of the children that read values (inspect --deep).
  double values_timeout_s() const { return timeout_given ? timeout_s : kDefaultValuesTimeoutS; }

  void add_to(po::options_description& options);
  void check() const;  // throws UsageError naming --timeout
};

// How validating one file in a child ended.
struct ChildValidation {
  std::string problem;   // empty when the child exited with 0; else one line ("crashed while reading FILE:/object (signal 11)")
  bool crashed = false;  // the child died of a signal or hung
  bool ran = true;       // false: no child could be started (pipe or fork failed)
};

// Opens and validates `path` in a child process whose problems are dropped (the caller finds them
// again when it opens the file itself).
ChildValidation validate_in_child(const std::string& path, double silence_limit_s);

// In a child: sends "@OBJECT" through `send` before each object the reader touches (io/read_trace.hpp).
// `send` must outlive the reads.
void trace_reads_to_parent(const std::function<void(const std::string&)>& send);

// The one line for a child that did not finish reading `object` of `file`.
std::string child_problem(const ChildOutcome& outcome, const std::string& file, const std::string& object);

// DumpSet::open, after validating every file in a child unless `containment.trusted`; under MPI
// the ranks then check they opened the same files (cli/rank_inputs.hpp). Throws
// ContainedCrash with the child's line when one crashed or hung, InputError when none could be
// started. A child that ended with an error of ours (an exception) is not a crash: the open here
// meets the same error and reports it as usual.
io::DumpSet open_dumps(const std::vector<std::string>& paths, const ContainmentOptions& containment);

// The result files a command reads (basis, dynamics: `expected` names them for messages), each
// read whole in a child first (io/hdf5_walk.hpp) unless `containment.trusted`: a crash or a hang
// there throws ContainedCrash naming the file and the object, as open_dumps does; an error of
// ours in the child is left for the in-process reader to meet and report.
void validate_result_files(const std::vector<std::string>& paths, const std::string& expected,
                           const ContainmentOptions& containment);
inline constexpr const char* kBasisFileKind = "a basis file (wam-separability basis)";
inline constexpr const char* kDynamicsFileKind = "a dynamics file (docs/dynamics-format.md)";

}  // namespace wam::cli
