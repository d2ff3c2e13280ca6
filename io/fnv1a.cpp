#include "io/fnv1a.hpp"

#include <fmt/format.h>

namespace wam::io {

std::string digest_text(std::uint64_t digest) { return fmt::format("{:016x}", digest); }

}  // namespace wam::io
