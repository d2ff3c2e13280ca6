#pragma once
#include <stdexcept>
#include <string>


namespace wam {

// A problem with the user's input or environment: the message is one line naming the file,
// the object and what was expected. The CLI prints it and exits non-zero. Names in the message
// may come from a file: they are escaped (io::printable), so the line stays one line.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message);  // io/error.cpp
  explicit InputError(const char* message) : InputError(std::string(message)) {}
};

// A bad option value: unusable on its own (--scale foo, --tasks 0) or for the dumps given
// (--tasks nosuch, -k above D). The message is one line naming the option; the CLI exits 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace wam
