#include "wamsep/error.hpp"

#include "io/printable_text.hpp"

namespace wam {

InputError::InputError(const std::string& message) : std::runtime_error(io::printable(message)) {}

ParameterError::ParameterError(Parameter parameter, const std::string& detail)
    : std::invalid_argument(io::printable(std::string(name_of(parameter)) + ": " + detail)),
      parameter_(parameter),
      detail_offset_(std::char_traits<char>::length(name_of(parameter)) + 2) {}

}  // namespace wam
