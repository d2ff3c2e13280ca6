#include "wamsep/error.hpp"

#include "io/printable_text.hpp"

namespace wam {

InputError::InputError(const std::string& message) : std::runtime_error(io::printable(message)) {}

}  // namespace wam
