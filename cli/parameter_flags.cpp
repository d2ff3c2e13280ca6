#include "cli/parameter_flags.hpp"

namespace wam::cli {

const char* parameter_flag(Parameter parameter) {
  const ParameterSpelling* spelling = parameter_spelling(parameter);
  return spelling != nullptr ? spelling->flag : nullptr;
}

std::string usage_message(const ParameterError& error) {
  const char* flag = parameter_flag(error.parameter());
  return flag != nullptr ? std::string(flag) + ": " + error.detail() : std::string(error.what());
}

}  // namespace wam::cli
