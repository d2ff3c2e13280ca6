#include "io/atomic_output.hpp"

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <mutex>
#include <unistd.h>

#include "io/error.hpp"

namespace wam::io {
namespace {

// The registry of live temporaries, read by the signal handler: fixed storage, atomic flags.
// Flags and paths are apart and constant-initialised, so the 1 MiB of paths stays untouched
// (no page faults at start-up) until a slot is used.
constexpr int kSlots = 256;
constexpr std::size_t kPathBytes = 4096;
constinit std::array<std::atomic<bool>, kSlots> live_slots{};
constinit char slot_paths[kSlots][kPathBytes]{};
std::mutex registry_mutex;  // writers only; the handler reads lock-free

void unlink_live_temporaries(int signal_number) {
  for (int i = 0; i < kSlots; ++i)
    if (live_slots[i].load()) ::unlink(slot_paths[i]);
  std::signal(signal_number, SIG_DFL);  // then die of the same signal (exit status shows it)
  std::raise(signal_number);
}

void install_handlers_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int s : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old {};
      if (sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;  // keep nohup's choice
      struct sigaction action {};
      action.sa_handler = unlink_live_temporaries;
      sigemptyset(&action.sa_mask);
      sigaction(s, &action, nullptr);
    }
    std::signal(SIGXFSZ, SIG_IGN);  // over a file-size limit: write() fails with EFBIG instead
  });
}

int register_temporary(const std::string& path) {
  install_handlers_once();
  if (path.size() >= kPathBytes) return -1;
  std::lock_guard lock(registry_mutex);
  for (int i = 0; i < kSlots; ++i) {
    if (live_slots[i].load()) continue;
    std::memcpy(slot_paths[i], path.c_str(), path.size() + 1);
    live_slots[i].store(true);
    return i;
  }
  return -1;
}

void unregister_temporary(int slot) {
  if (slot < 0) return;
  std::lock_guard lock(registry_mutex);
  live_slots[slot].store(false);
}

std::atomic<unsigned> sequence{0};

}  // namespace

AtomicOutput::AtomicOutput(std::string final_path) : final_path_(std::move(final_path)) {
  const std::filesystem::path target(final_path_);
  temporary_path_ = (target.parent_path() / ("." + target.filename().string() +
                                             fmt::format(".tmp-{}-{}", ::getpid(), sequence.fetch_add(1))))
                        .string();
  slot_ = register_temporary(temporary_path_);
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) std::remove(temporary_path_.c_str());
  unregister_temporary(slot_);
}

void AtomicOutput::commit() {
  if (std::rename(temporary_path_.c_str(), final_path_.c_str()) != 0)
    throw InputError(fmt::format("{}: cannot write output: {}", final_path_, std::strerror(errno)));
  committed_ = true;
  unregister_temporary(slot_);
  slot_ = -1;
}

void write_text_file(const std::string& path, const std::string& text) {
  AtomicOutput output(path);
  std::FILE* file = std::fopen(output.temporary_path().c_str(), "wb");
  if (!file) throw InputError(fmt::format("{}: cannot write output: {}", path, std::strerror(errno)));
  errno = 0;
  const bool written = std::fwrite(text.data(), 1, text.size(), file) == text.size();
  const bool flushed = std::fflush(file) == 0 && ::fsync(::fileno(file)) == 0;
  const int saved = errno;
  const bool closed = std::fclose(file) == 0;
  if (!written || !flushed || !closed)
    throw InputError(fmt::format("{}: cannot write output: {}", path, std::strerror(saved ? saved : errno ? errno : EIO)));
  output.commit();
}

void refuse_output_over_input(const std::string& option, const std::string& prefix,
                              const std::vector<std::string>& suffixes, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  if (prefix.empty()) return;
  for (const auto& suffix : suffixes) {
    const fs::path output(prefix + suffix);
    std::error_code error;
    const fs::path canonical_output = fs::weakly_canonical(output, error);
    for (const auto& input : inputs) {
      std::error_code e1, e2;
      const bool same = (!error && fs::weakly_canonical(input, e1) == canonical_output && !e1) ||
                        (fs::exists(output, e2) && fs::equivalent(output, input, e2));
      if (same)
        throw InputError(fmt::format("{} {}: writing {} would overwrite the input {}; choose another output name",
                                     option, prefix, output.string(), input));
    }
  }
}

}  // namespace wam::io
