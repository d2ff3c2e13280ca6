#pragma once
// The CLI option of each of the library's parameters (Parameter: the list in
// wamsep/parameter_list.hpp), and the line the CLI prints for a ParameterError: a usage error, exit 2.
#include <string>

#include "wamsep/error.hpp"

namespace wam::cli {

// "--tasks", "-C", ...: the option that sets `parameter` in every command that has it; nullptr for
// a parameter that no option sets (its default is always used).
const char* parameter_flag(Parameter parameter);

// "--tasks: 'x' is not in the dump (it holds a, b)": the option and the library's detail (the
// library's own line, error.what(), for a parameter that no option sets).
std::string usage_message(const ParameterError& error);

}  // namespace wam::cli
