#include "cli/child_process.hpp"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fmt/format.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

namespace wam::cli {
namespace {

void write_all(int fd, const std::string& text) {
  for (std::size_t done = 0; done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace

ChildOutcome run_in_child(const std::function<void(const std::function<void(const std::string&)>& send)>& work,
                          double silence_limit_s) {
  ChildOutcome outcome;
  int channel[2];
  if (::pipe(channel) != 0) {
    outcome.failure = fmt::format("cannot create a pipe: {}", std::strerror(errno));
    outcome.started = false;
    return outcome;
  }
  std::fflush(nullptr);
  const pid_t child = ::fork();
  if (child < 0) {
    outcome.failure = fmt::format("cannot fork: {}", std::strerror(errno));
    outcome.started = false;
    ::close(channel[0]);
    ::close(channel[1]);
    return outcome;
  }
  if (child == 0) {
    ::close(channel[0]);
    int status = 0;
    try {
      work([&](const std::string& line) { write_all(channel[1], line + "\n"); });
    } catch (const std::exception& error) {
      write_all(channel[1], fmt::format("internal error: {}\n", error.what()));
      status = 3;
    }
    ::_exit(status);
  }
  ::close(channel[1]);
  std::string text;
  char buffer[4096];
  const int wait_ms = silence_limit_s > 0 ? static_cast<int>(std::min(silence_limit_s * 1000, 2e9)) : -1;
  for (;;) {
    pollfd ready{channel[0], POLLIN, 0};
    const int polled = ::poll(&ready, 1, wait_ms);
    if (polled < 0 && errno == EINTR) continue;
    if (polled == 0) {  // silent for the whole limit: stuck (an HDF5 loop on damaged metadata)
      ::kill(child, SIGKILL);
      outcome.hung = true;
      break;
    }
    const ssize_t n = ::read(channel[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(channel[0]);
  for (std::size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos; start = end + 1)
    outcome.lines.push_back(text.substr(start, end - start));
  int status = 0;
  pid_t waited;
  while ((waited = ::waitpid(child, &status, 0)) < 0 && errno == EINTR) {
  }
  if (outcome.hung) {
    outcome.failure = fmt::format("no progress for {} s; stopped; --timeout S waits longer", silence_limit_s);
  } else if (waited != child) {
    outcome.failure = "no exit status";
  } else if (WIFSIGNALED(status)) {
    outcome.crashed = true;
    outcome.failure = fmt::format("signal {}", WTERMSIG(status));
  } else if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    outcome.failure = WIFEXITED(status) ? fmt::format("exit status {}", WEXITSTATUS(status)) : "no exit status";
  }
  return outcome;
}

}  // namespace wam::cli
