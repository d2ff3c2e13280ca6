#include "io/input_file.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

namespace wam::io {
namespace {

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  return "not a plain file";
}

std::string not_regular(const std::string& path, mode_t mode, const std::string& expected) {
  return fmt::format("{}: cannot open: is {}, not a regular file; expected {}", path, kind_of(mode), expected);
}

}  // namespace

std::optional<std::string> refuse_input_file(const std::string& path, const std::string& expected) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) {
    if (errno == ENOENT || errno == ENOTDIR) return fmt::format("{}: cannot open: no such file", path);
    return fmt::format("{}: cannot open: {}", path, std::strerror(errno));
  }
  if (!S_ISREG(info.st_mode)) return not_regular(path, info.st_mode, expected);
  // The path may have been replaced since the stat: O_NONBLOCK keeps even a FIFO's open from
  // waiting, and the type is checked again on what was opened.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return fmt::format("{}: cannot open: {}", path, errno == EACCES ? "permission denied" : std::strerror(errno));
  const bool regular = ::fstat(fd, &info) == 0 && S_ISREG(info.st_mode);
  ::close(fd);
  if (!regular) return not_regular(path, info.st_mode, expected);
  return std::nullopt;
}

}  // namespace wam::io
