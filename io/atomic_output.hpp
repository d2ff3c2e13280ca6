#pragma once
// An output file that appears under its final name only when complete: written to a temporary
// name in the same folder, renamed into place by commit(), removed if never committed.
#include <string>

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
  bool committed_ = false;
};

// Writes text to path atomically (temporary + rename). Throws InputError on any failure.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace wam::io
