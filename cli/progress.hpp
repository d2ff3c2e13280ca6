#pragma once
// A progress line on stderr, drawn only when stderr is a terminal (quiet in pipes, logs and CI):
// "basis [##########..........] 267.0k/491.5k rows (all passes), 285.4k rows/s, ETA 1s", cut to the
// terminal's width.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <sys/ioctl.h>
#include <unistd.h>

#include <fmt/format.h>

namespace wam::cli {

// 0.5 -> "0.5", 350 -> "350", 12345 -> "12.3k", 2.5e6 -> "2.5M".
inline std::string compact_count(double value) {
  if (!(value >= 0) || !std::isfinite(value)) return "?";
  if (value < 10) return fmt::format("{:.1f}", value);
  if (value < 999.5) return fmt::format("{:.0f}", value);
  const char* suffixes[] = {"k", "M", "G", "T"};
  int i = 0;
  for (value /= 1000; value >= 999.95 && i < 3; ++i) value /= 1000;
  return fmt::format("{:.1f}{}", value, suffixes[i]);
}

// 7.2 -> "7s", 125 -> "2m05s", 7500 -> "2h05m" (rounded to the second).
inline std::string duration_text(double seconds) {
  if (!(seconds >= 0) || !std::isfinite(seconds)) return "?";
  const auto s = static_cast<std::int64_t>(std::llround(seconds));
  if (s < 60) return fmt::format("{}s", s);
  if (s < 3600) return fmt::format("{}m{:02}s", s / 60, s % 60);
  return fmt::format("{}h{:02}m", s / 3600, s / 60 % 60);
}

// A count as the line shows it: exact below 100000, else compact ("168.0k", "2.5M").
inline std::string count_text(std::int64_t count) {
  return count < 100000 ? std::to_string(count) : compact_count(static_cast<double>(count));
}

// The line for `done` of `total` units after `elapsed_s` seconds: the bar, the counts with their
// unit (and `note`, in parentheses, if any), the rate and the time left at that rate ("ETA ?" until
// a rate is known: nothing done, or under half a second), or the time taken once done == total.
inline std::string progress_line(const std::string& label, const std::string& unit, const std::string& note, std::int64_t done,
                                 std::int64_t total, double elapsed_s) {
  constexpr int kWidth = 20;
  const double fraction = total > 0 ? std::clamp(double(done) / double(total), 0.0, 1.0) : 0.0;
  const int filled = static_cast<int>(kWidth * fraction);
  std::string line = fmt::format("{} [{}{}] {}/{} {}", label, std::string(filled, '#'), std::string(kWidth - filled, '.'),
                                 count_text(done), count_text(total), unit);
  if (!note.empty()) line += fmt::format(" ({})", note);
  const bool rate_known = done > 0 && elapsed_s >= 0.5;
  const double rate = rate_known ? double(done) / elapsed_s : 0.0;
  if (rate_known) line += fmt::format(", {} {}/s", compact_count(rate), unit);
  if (done >= total) line += fmt::format(", done in {}", duration_text(elapsed_s));
  else line += fmt::format(", ETA {}", rate_known ? duration_text(double(total - done) / rate) : "?");
  return line;
}

class Progress {
 public:
  // `unit`: what is counted, plural ("rows", "slabs"); `note`: what the count covers ("all passes").
  Progress(std::string label, std::string unit, std::string note = "")
      : label_(std::move(label)), unit_(std::move(unit)), note_(std::move(note)), enabled_(::isatty(STDERR_FILENO) == 1),
        start_(std::chrono::steady_clock::now()) {}
  ~Progress() { finish(); }

  void update(std::int64_t done, std::int64_t total) {
    if (!enabled_ || total <= 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    std::string line = progress_line(label_, unit_, note_, done, total, std::chrono::duration<double>(now - start_).count());
    winsize size{};
    if (::ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 1 && line.size() >= size.ws_col)
      line.resize(size.ws_col - 1);  // a wrapped line cannot be redrawn with '\r'
    fmt::print(stderr, "\r{}\x1b[K", line);  // ESC [K: erase what a longer line before left
    std::fflush(stderr);
    drawn_ = true;
  }
  void finish() {
    if (drawn_) fmt::print(stderr, "\n");
    drawn_ = false;
  }

 private:
  std::string label_, unit_, note_;
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_{};
};

}  // namespace wam::cli
