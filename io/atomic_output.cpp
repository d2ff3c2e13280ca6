#include "io/atomic_output.hpp"

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <fcntl.h>
#include <mutex>
#include <pthread.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "wamsep/error.hpp"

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

// The handler and the sections that create or rename temporaries exclude each other: `state` is
// the number of such sections running (>= 0), or kDying once a handler has begun to unlink the
// temporaries. A handler that finds a section running leaves the signal in `deferred_signal` for
// the last section to raise on leaving; a section that finds kDying waits for the process to end.
// So no temporary is created after the handler's unlinking, and no set is left half renamed.
constexpr int kDying = -1;
constinit std::atomic<int> state{0};
constinit std::atomic<int> deferred_signal{0};

void unlink_live_temporaries(int signal_number) {
  deferred_signal.store(signal_number);  // before looking at state: a section leaving after this sees it
  for (int s = state.load();;) {
    if (s != 0) return;  // > 0: the last section raises it; kDying: another thread is ending the process
    if (state.compare_exchange_weak(s, kDying)) break;
  }
  deferred_signal.store(0);
  for (int i = 0; i < kSlots; ++i)
    if (live_slots[i].load()) ::unlink(slot_paths[i]);
  std::signal(signal_number, SIG_DFL);  // then die of the same signal (exit status shows it)
  std::raise(signal_number);
}

// A section during which a catchable signal waits (see state). Blocking the signals in this
// thread too means the one thread that would otherwise run the handler here gets it afterwards.
class HeldSignals {
 public:
  HeldSignals() {
    sigset_t held;
    sigemptyset(&held);
    for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&held, s);
    pthread_sigmask(SIG_BLOCK, &held, &previous_);
    for (int s = state.load();;) {
      if (s == kDying) {
        for (;;) ::pause();  // the handler on another thread is ending the process
      }
      if (state.compare_exchange_weak(s, s + 1)) break;
    }
  }
  ~HeldSignals() {
    if (state.fetch_sub(1) == 1)
      if (const int signal_number = deferred_signal.exchange(0)) std::raise(signal_number);
    pthread_sigmask(SIG_SETMASK, &previous_, nullptr);  // a signal blocked meanwhile is delivered here
  }
  HeldSignals(const HeldSignals&) = delete;
  HeldSignals& operator=(const HeldSignals&) = delete;

 private:
  sigset_t previous_;
};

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

[[noreturn]] void throw_write_error(const std::string& path, int error) {
  throw InputError(fmt::format("{}: cannot write output: {}", path, std::strerror(error ? error : EIO)));
}

}  // namespace

AtomicOutput::AtomicOutput(std::string final_path) : final_path_(std::move(final_path)) {
  const std::filesystem::path target(final_path_);
  temporary_path_ = (target.parent_path() / ("." + target.filename().string() +
                                             fmt::format(".tmp-{}-{}", ::getpid(), sequence.fetch_add(1))))
                        .string();
  install_handlers_once();
  // Registered and created in one section: a signal handler never misses a temporary made
  // while it unlinks (the writer threads write through the descriptor, never by name).
  HeldSignals held;
  slot_ = register_temporary(temporary_path_);
  descriptor_ = ::open(temporary_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (descriptor_ < 0) {
    const int error = errno;
    unregister_temporary(slot_);
    slot_ = -1;
    throw_write_error(final_path_, error);
  }
}

AtomicOutput::~AtomicOutput() {
  if (descriptor_ >= 0) ::close(descriptor_);
  if (!committed_) ::unlink(temporary_path_.c_str());
  unregister_temporary(slot_);
}

void AtomicOutput::close_descriptor() {
  if (descriptor_ < 0) return;
  const int result = ::close(descriptor_);
  descriptor_ = -1;
  if (result != 0) throw_write_error(final_path_, errno);
}

void AtomicOutput::sync() {
  if (descriptor_ < 0) throw std::logic_error(fmt::format("{}: temporary synced after its close", final_path_));
  if (::fsync(descriptor_) != 0) throw_write_error(final_path_, errno);
}

void AtomicOutput::commit() { commit_all({this}); }

void commit_all(const std::vector<AtomicOutput*>& outputs) {
  for (AtomicOutput* output : outputs) output->close_descriptor();
  const AtomicOutput* failed = nullptr;
  int error = 0;
  {
    HeldSignals held;
    for (AtomicOutput* output : outputs) {
      if (std::rename(output->temporary_path_.c_str(), output->final_path_.c_str()) != 0) {
        failed = output;
        error = errno;
        break;
      }
      output->committed_ = true;
      unregister_temporary(output->slot_);
      output->slot_ = -1;
    }
  }  // a signal held back is delivered here, the set whole
  if (failed) throw_write_error(failed->final_path_, error);
}

OutputLock::OutputLock(const std::string& folder) {
  path_ = (std::filesystem::path(folder.empty() ? "." : folder) / kFileName).string();
  install_handlers_once();
  for (;;) {
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) throw InputError(fmt::format("{}: cannot create the lock file of the output folder: {}", path_, std::strerror(errno)));
    int locked;
    while ((locked = ::flock(fd, LOCK_EX)) != 0 && errno == EINTR) {
    }
    if (locked != 0) {
      const int error = errno;
      ::close(fd);
      throw InputError(fmt::format("{}: cannot lock the output folder: {}", path_, std::strerror(error)));
    }
    // The holder before us removes the file on release: a lock on a removed (or replaced) file
    // excludes no one, so it is dropped and taken again on the file now under the name.
    struct stat held {}, named {};
    if (::fstat(fd, &held) == 0 && ::stat(path_.c_str(), &named) == 0 && held.st_dev == named.st_dev && held.st_ino == named.st_ino) {
      HeldSignals section;  // registered only once held: the handler never removes another run's lock file
      descriptor_ = fd;
      slot_ = register_temporary(path_);
      return;
    }
    ::close(fd);
  }
}

OutputLock::~OutputLock() {
  // Unregistered, removed and released in one section: no handler removes a successor's file.
  HeldSignals section;
  unregister_temporary(slot_);
  ::unlink(path_.c_str());
  ::close(descriptor_);
}

void write_temporary(AtomicOutput& output, std::string_view bytes) {
  const int fd = output.descriptor();
  if (fd < 0) throw std::logic_error(fmt::format("{}: temporary written twice", output.final_path()));
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw_write_error(output.final_path(), n < 0 ? errno : ENOSPC);
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) throw_write_error(output.final_path(), errno);
  output.close_descriptor();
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
