#include "io/atomic_output.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <unistd.h>

#include "io/error.hpp"

namespace wam::io {

AtomicOutput::AtomicOutput(std::string final_path) : final_path_(std::move(final_path)) {
  const std::filesystem::path target(final_path_);
  temporary_path_ = (target.parent_path() / ("." + target.filename().string() + fmt::format(".tmp-{}", ::getpid()))).string();
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) std::remove(temporary_path_.c_str());
}

void AtomicOutput::commit() {
  if (std::rename(temporary_path_.c_str(), final_path_.c_str()) != 0)
    throw InputError(fmt::format("{}: cannot write output: {}", final_path_, std::strerror(errno)));
  committed_ = true;
}

void write_text_file(const std::string& path, const std::string& text) {
  AtomicOutput output(path);
  std::FILE* file = std::fopen(output.temporary_path().c_str(), "wb");
  if (!file) throw InputError(fmt::format("{}: cannot write output: {}", path, std::strerror(errno)));
  const bool written = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  const bool flushed = std::fflush(file) == 0 && ::fsync(::fileno(file)) == 0;
  const bool closed = std::fclose(file) == 0;
  if (!written || !flushed || !closed)
    throw InputError(fmt::format("{}: cannot write output: {}", path, std::strerror(errno ? errno : EIO)));
  output.commit();
}

}  // namespace wam::io
