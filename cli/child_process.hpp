#pragma once
// Runs work in a forked child process, so that a crash inside a library (HDF5 on a damaged file)
// ends the child instead of the caller. The child sends lines back through a pipe.
#include <functional>
#include <string>
#include <vector>

namespace wam::cli {

struct ChildOutcome {
  std::vector<std::string> lines;  // what the child sent, in order
  std::string failure;             // empty when the child exited with 0; else "signal 11", "exit status 3", "cannot fork: ..."
  bool crashed = false;            // the child was killed by a signal
  bool hung = false;               // the child sent nothing for `silence_limit_s` and was killed
  bool started = true;             // false: no child ran (the pipe or the fork failed)
};

// `work` runs in the child with a function that sends one line (no newline in it) to the parent.
// A C++ exception leaving `work` is sent as a line "internal error: ..." and ends the child with 3.
// A child that sends nothing for `silence_limit_s` seconds (> 0) is killed (SIGKILL): a hang.
ChildOutcome run_in_child(const std::function<void(const std::function<void(const std::string&)>& send)>& work,
                          double silence_limit_s = 0);

}  // namespace wam::cli
