#pragma once
// An output file that appears under its final name only when complete: written to a temporary
// name in the same folder, renamed into place by commit(), removed if never committed — also
// when the process is stopped by SIGINT, SIGTERM or SIGHUP: live temporaries are kept in a
// registry that a signal handler unlinks before re-raising the signal. A signal that arrives
// while a temporary is being created, or while temporaries are being renamed into place, waits
// until that is done (commit_all), so a set of outputs is never left half renamed by a
// catchable signal.
// SIGXFSZ is ignored, so that a file-size limit makes the write fail (an error, old output
// untouched) instead of killing the process.
#include <string>
#include <string_view>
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
  // The temporary, created empty by the constructor, open for writing until write_temporary or
  // commit closes it (-1 then). Writers that reopen it by name (HDF5) may ignore it.
  int descriptor() const { return descriptor_; }
  // Closes the descriptor. Throws InputError if that fails (a write-back error).
  void close_descriptor();
  // fsync of the temporary through the descriptor, for writers that wrote it by name (HDF5).
  // Throws InputError if that fails (a write-back error, a full disk).
  void sync();
  // Renames the temporary into place. Throws InputError if that fails.
  void commit();

 private:
  friend void commit_all(const std::vector<AtomicOutput*>& outputs);
  std::string final_path_;
  std::string temporary_path_;
  int slot_ = -1;  // registry slot of the live temporary
  int descriptor_ = -1;
  bool committed_ = false;
};

// Renames every temporary into place as one step: SIGINT, SIGTERM and SIGHUP are held back
// (blocked in this thread, deferred by the handler in any other) until the last rename is done,
// then delivered. Throws InputError if a rename fails; the renames before it are not undone.
void commit_all(const std::vector<AtomicOutput*>& outputs);

// Writers of one folder take turns: an exclusive flock(2) on the hidden file FOLDER/.wam-separability.lock,
// held from before a set's first temporary until after its last rename, so that runs writing to
// one -o at once leave the set of one of them, whole (the second waits for the first's renames).
// The file is removed on release (and by the signal handler while held); a waiter that finds its
// lock file gone takes a new one. Not re-entrant: one lock per folder per process at a time.
class OutputLock {
 public:
  // Blocks until held. Throws InputError naming the lock file if it cannot be created or locked.
  explicit OutputLock(const std::string& folder);
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;
  ~OutputLock();
  static constexpr const char* kFileName = ".wam-separability.lock";

 private:
  std::string path_;
  int descriptor_ = -1;
  int slot_ = -1;
};

// Writes bytes to the output's temporary through its descriptor, syncs and closes it. Throws
// InputError naming the final path.
void write_temporary(AtomicOutput& output, std::string_view bytes);


// Throws InputError "OPTION PATH: is the input INPUT; ..." when prefix + any suffix names the
// same file as an input (compared through symlinks: weakly_canonical, then equivalent).
void refuse_output_over_input(const std::string& option, const std::string& prefix,
                              const std::vector<std::string>& suffixes, const std::vector<std::string>& inputs);

}  // namespace wam::io
