#pragma once
// An output file that appears under its final name only when complete: written to a temporary
// name in the same folder, renamed into place by commit(), removed if never committed — also
// when the process is stopped by SIGINT, SIGTERM or SIGHUP: live temporaries are kept in a
// registry that a signal handler unlinks before re-raising the signal. SIGXFSZ is ignored, so
// that a file-size limit makes the write fail (an error, old output untouched) instead of
// killing the process.
#include <string>
#include <vector>

namespace wam::io {

class AtomicOutput {
 public:
  explicit AtomicOutput(std::string final_path);
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;
  ~AtomicOutput();

  const std::string& temporary_path() const { return temporary_path_; }
  const std::string& final_path() const { return final_path_; }
  // Renames the temporary into place. Throws InputError if that fails.
  void commit();

 private:
  std::string final_path_;
  std::string temporary_path_;
  int slot_ = -1;  // registry slot of the live temporary
  bool committed_ = false;
};

// Writes text to path atomically (temporary + rename). Throws InputError on any failure.
void write_text_file(const std::string& path, const std::string& text);

// Throws InputError "OPTION PATH: is the input INPUT; ..." when prefix + any suffix names the
// same file as an input (compared through symlinks: weakly_canonical, then equivalent).
void refuse_output_over_input(const std::string& option, const std::string& prefix,
                              const std::vector<std::string>& suffixes, const std::vector<std::string>& inputs);

}  // namespace wam::io
