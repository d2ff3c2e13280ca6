#include "io/printable_text.hpp"

#include <fmt/format.h>
#include <iterator>

namespace wam::io {

std::size_t utf8_sequence_length(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  if (lead < 0x80) return 1;
  std::size_t length = 0;
  unsigned char low = 0x80, high = 0xBF;  // the range of the second byte (no overlong forms, no surrogates)
  if (lead >= 0xC2 && lead <= 0xDF) length = 2;
  else if (lead >= 0xE0 && lead <= 0xEF) length = 3, low = lead == 0xE0 ? 0xA0 : 0x80, high = lead == 0xED ? 0x9F : 0xBF;
  else if (lead >= 0xF0 && lead <= 0xF4) length = 4, low = lead == 0xF0 ? 0x90 : 0x80, high = lead == 0xF4 ? 0x8F : 0xBF;
  else return 0;
  if (i + length > text.size()) return 0;
  if (byte(i + 1) < low || byte(i + 1) > high) return 0;
  for (std::size_t k = 2; k < length; ++k)
    if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
  return length;
}

std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') out += "\\n", ++i;
    else if (c == '\r') out += "\\r", ++i;
    else if (c == '\t') out += "\\t", ++i;
    else if (c < 0x20 || c == 0x7F) fmt::format_to(std::back_inserter(out), "\\x{:02x}", c), ++i;
    else if (c < 0x80) out += static_cast<char>(c), ++i;
    else if (const std::size_t length = utf8_sequence_length(text, i); length == 0) {
      fmt::format_to(std::back_inserter(out), "\\x{:02x}", c), ++i;
    } else {
      const auto second = static_cast<unsigned char>(text[i + 1]);
      const bool c1 = c == 0xC2 && second < 0xA0;                                       // U+0080..U+009F
      const bool line_break = c == 0xE2 && second == 0x80 && (text[i + 2] == '\xA8' || text[i + 2] == '\xA9');  // U+2028/9
      if (c1) fmt::format_to(std::back_inserter(out), "\\u{:04x}", second);
      else if (line_break) fmt::format_to(std::back_inserter(out), "\\u{:04x}", text[i + 2] == '\xA8' ? 0x2028 : 0x2029);
      else out.append(text.substr(i, length));
      i += length;
    }
  }
  return out;
}

std::string shell_word(const std::string& word) {
  if (!word.empty() &&
      word.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+./,:=") == std::string::npos)
    return word;
  std::string quoted = "'";
  for (char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

}  // namespace wam::io
