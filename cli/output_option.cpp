#include "cli/output_option.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <unistd.h>

#include "cli/command.hpp"

namespace wam::cli {
namespace {

namespace fs = std::filesystem;

std::string kind_of(fs::file_type type) {
  switch (type) {
    case fs::file_type::directory: return "a folder";
    case fs::file_type::character: return "a character device";
    case fs::file_type::block: return "a block device";
    case fs::file_type::fifo: return "a FIFO";
    case fs::file_type::socket: return "a socket";
    default: return "not a regular file";
  }
}

// The type of what path names (following symlinks), or not_found.
fs::file_type type_of(const std::string& path) {
  std::error_code error;
  return fs::status(path, error).type();
}

}  // namespace

std::string output_prefix(const std::string& value, const std::vector<std::string>& suffixes) {
  std::size_t longest = 0;
  for (const auto& suffix : suffixes)
    if (suffix.size() > longest && value.size() > suffix.size() && value.ends_with(suffix) && value[value.size() - suffix.size() - 1] != '/')
      longest = suffix.size();
  return value.substr(0, value.size() - longest);
}

void check_output_option(const std::string& value, OutputKind kind, const std::vector<std::string>& suffixes) {
  if (value.empty()) throw UsageError("-o: empty output name");
  const fs::path path(value);
  if (kind == OutputKind::folder) {
    const auto type = type_of(value);
    if (type != fs::file_type::not_found && type != fs::file_type::directory)
      throw UsageError(fmt::format("-o {}: is {}; expected a folder for the report (created if missing)", value, kind_of(type)));
    return;
  }
  const std::string expected = kind == OutputKind::prefix ? "a name prefix for the output files, e.g. DIR/out"
                                                          : "a file name, e.g. DIR/out.h5";
  const std::string name = path.filename().string();
  if (name.empty() || name == "." || name == "..")
    throw UsageError(fmt::format("-o {}: names a folder; expected {}", value, expected));
  const std::string folder = path.parent_path().empty() ? "." : path.parent_path().string();
  if (type_of(folder) != fs::file_type::directory)
    throw UsageError(fmt::format("-o {}: the folder {} does not exist; expected {}", value, folder, expected));
  if (::access(folder.c_str(), W_OK | X_OK) != 0)
    throw UsageError(fmt::format("-o {}: cannot write in the folder {}: {}", value, folder, std::strerror(errno)));
  if (kind == OutputKind::prefix) {
    const auto type = type_of(value);
    if (type != fs::file_type::not_found && type != fs::file_type::regular && type != fs::file_type::directory)
      throw UsageError(fmt::format("-o {}: is {}; expected {}", value, kind_of(type), expected));
  }
  for (const auto& suffix : suffixes) {
    const auto type = type_of(value + suffix);
    if (type != fs::file_type::not_found && type != fs::file_type::regular)
      throw UsageError(fmt::format("-o {}: {} is {}, which an output would replace", value, value + suffix, kind_of(type)));
  }
}

}  // namespace wam::cli
