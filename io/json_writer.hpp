#pragma once
// A small streaming JSON writer: keys in insertion order, numbers printed by fmt's shortest
// round-trip form (so equal doubles always give identical text), non-finite numbers as null.
#include <cmath>
#include <cstdint>
#include <iterator>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include "io/printable_text.hpp"
#include "io/value.hpp"

namespace wam::io {

class JsonWriter {
 public:
  JsonWriter& begin_object() { open('{'); return *this; }
  JsonWriter& end_object() { close('}'); return *this; }
  JsonWriter& begin_array() { open('['); return *this; }
  JsonWriter& end_array() { close(']'); return *this; }
  JsonWriter& key(const std::string& name) {
    separate();
    append_quoted(name);
    text_ += ": ";
    after_key_ = true;
    return *this;
  }
  JsonWriter& value(const std::string& v) { return value(std::string_view(v)); }
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& value(std::string_view v) {
    start_value();
    append_quoted(v);
    return *this;
  }
  JsonWriter& value(bool v) { return raw(v ? "true" : "false"); }
  JsonWriter& null_value() { return raw("null"); }
  JsonWriter& value(double v) { return std::isfinite(v) ? number(v) : raw("null"); }
  JsonWriter& value(std::int64_t v) { return number(v); }
  JsonWriter& value(int v) { return number(static_cast<std::int64_t>(v)); }
  JsonWriter& value(std::uint64_t v) { return number(v); }
  // A typed option: a string, boolean, number or list as such.
  JsonWriter& value(const Value& v) {
    std::visit([&](const auto& x) {
      if constexpr (requires { x.begin(); } && !std::is_convertible_v<decltype(x), std::string>) values(x);
      else value(x);
    }, v);
    return *this;
  }
  template <typename T>
  JsonWriter& values(const std::vector<T>& list) {
    begin_array();
    for (const auto& item : list) value(item);
    return end_array();
  }
  template <typename T>
  JsonWriter& field(const std::string& name, const T& v) {
    key(name);
    if constexpr (requires { v.begin(); } && !std::is_convertible_v<T, std::string>) return values(v);
    else return value(v);
  }
  const std::string& str() const& { return text_; }
  std::string str() && { return std::move(text_); }  // a finished document leaves without a copy
  void reserve(std::size_t bytes) { text_.reserve(bytes); }

 private:
  // JSON text is UTF-8 (RFC 8259): a byte that is not part of a valid sequence becomes U+FFFD.
  void append_quoted(std::string_view s) {
    text_ += '"';
    for (std::size_t i = 0; i < s.size(); ++i) {
      const auto c = static_cast<unsigned char>(s[i]);
      if (c >= 0x80) {
        const std::size_t length = utf8_sequence_length(s, i);
        if (length == 0) text_ += "\\ufffd";
        else text_.append(s.substr(i, length)), i += length - 1;
        continue;
      }
      switch (c) {
        case '"': text_ += "\\\""; break;
        case '\\': text_ += "\\\\"; break;
        case '\n': text_ += "\\n"; break;
        case '\t': text_ += "\\t"; break;
        case '\r': text_ += "\\r"; break;
        default:
          if (c < 0x20) fmt::format_to(std::back_inserter(text_), "\\u{:04x}", c);
          else text_ += static_cast<char>(c);
      }
    }
    text_ += '"';
  }
  void newline_and_indent() {
    text_ += '\n';
    text_.append(2 * first_.size(), ' ');
  }
  void separate() {
    if (after_key_) return;
    if (!first_.empty() && !first_.back()) text_ += ',';
    if (!first_.empty()) {
      newline_and_indent();
      first_.back() = false;
    }
  }
  void start_value() {
    separate();
    after_key_ = false;
  }
  template <typename T>
  JsonWriter& number(T v) {  // formatted in place, without a temporary string
    start_value();
    fmt::format_to(std::back_inserter(text_), "{}", v);
    return *this;
  }
  JsonWriter& raw(std::string_view v) {
    start_value();
    text_ += v;
    return *this;
  }
  void open(char c) {
    start_value();
    text_ += c;
    first_.push_back(true);
  }
  void close(char c) {
    const bool empty = first_.back();
    first_.pop_back();
    if (!empty) newline_and_indent();
    text_ += c;
    if (first_.empty()) text_ += '\n';
  }

  std::string text_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

}  // namespace wam::io
