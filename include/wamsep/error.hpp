#pragma once
#include <cstddef>
#include <iterator>
#include <stdexcept>
#include <string>

#include "wamsep/parameter_list.hpp"

namespace wam {

// A problem with the user's input or environment: the message is one line naming the file,
// the object and what was expected. The CLI prints it and exits non-zero. Names in the message
// may come from a file: they are escaped (io::printable), so the line stays one line. The
// message is in the library's terms (no CLI option): a caller may add its own as context.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message);
  explicit InputError(const char* message) : InputError(std::string(message)) {}
};

// Every parameter of the library that a caller can give a bad value (liblinear's
// check_parameter): a field of an options struct, or what a parse_* function reads. Listed once,
// in wamsep/parameter_list.hpp.
enum class Parameter {
#define WAM_PARAMETER_ENUMERATOR(enumerator, name) enumerator,
  WAM_PARAMETERS(WAM_PARAMETER_ENUMERATOR)
#undef WAM_PARAMETER_ENUMERATOR
};

// Every enumerator of Parameter, in declaration order.
inline constexpr Parameter kParameters[] = {
#define WAM_PARAMETER_VALUE(enumerator, name) Parameter::enumerator,
    WAM_PARAMETERS(WAM_PARAMETER_VALUE)
#undef WAM_PARAMETER_VALUE
};

// The parameter as the library's API spells it: "SweepSelection::tasks", "MetricOptions::svm.C".
// nullptr for a value that is no enumerator.
inline const char* parameter_name(Parameter parameter) {
  constexpr const char* kNames[] = {
#define WAM_PARAMETER_NAME(enumerator, name) name,
      WAM_PARAMETERS(WAM_PARAMETER_NAME)
#undef WAM_PARAMETER_NAME
  };
  const auto index = static_cast<std::size_t>(parameter);
  return index < std::size(kNames) ? kNames[index] : nullptr;
}

// A bad parameter value, unusable on its own (scaling "foo", tasks 0) or for the dumps given
// (a task or layer they do not hold). what() is one line, "<parameter_name>: <detail>", in the
// library's terms; detail() is what is wrong and what is expected, for a caller that names the
// parameter its own way (the CLI: "--tasks: <detail>", exit 2). Names in it are escaped as in
// InputError.
class ParameterError : public std::invalid_argument {
 public:
  ParameterError(Parameter parameter, const std::string& detail);

  Parameter parameter() const noexcept { return parameter_; }
  const char* detail() const noexcept { return what() + detail_offset_; }

 private:
  static const char* name_of(Parameter parameter) {
    const char* name = parameter_name(parameter);
    return name != nullptr ? name : "?";
  }
  Parameter parameter_;
  std::size_t detail_offset_;
};

}  // namespace wam
