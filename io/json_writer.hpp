#pragma once
// A small streaming JSON writer: keys in insertion order, numbers printed by fmt's shortest
// round-trip form (so equal doubles always give identical text), non-finite numbers as null.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace wam::io {

class JsonWriter {
 public:
  JsonWriter& begin_object() { open('{'); return *this; }
  JsonWriter& end_object() { close('}'); return *this; }
  JsonWriter& begin_array() { open('['); return *this; }
  JsonWriter& end_array() { close(']'); return *this; }
  JsonWriter& key(const std::string& name) {
    separate();
    text_ += quote(name) + ": ";
    after_key_ = true;
    return *this;
  }
  JsonWriter& value(const std::string& v) { return raw(quote(v)); }
  JsonWriter& value(const char* v) { return raw(quote(v)); }
  JsonWriter& value(bool v) { return raw(v ? "true" : "false"); }
  JsonWriter& null_value() { return raw("null"); }
  JsonWriter& value(double v) { return raw(std::isfinite(v) ? fmt::format("{}", v) : "null"); }
  JsonWriter& value(std::int64_t v) { return raw(fmt::format("{}", v)); }
  JsonWriter& value(int v) { return value(static_cast<std::int64_t>(v)); }
  JsonWriter& value(std::uint64_t v) { return raw(fmt::format("{}", v)); }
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
  const std::string& str() const { return text_; }

  static std::string quote(const std::string& s) {
    std::string out = "\"";
    for (unsigned char c : s) {
      switch (c) {
        case '"': out += "\\\""; break;
        case '\\': out += "\\\\"; break;
        case '\n': out += "\\n"; break;
        case '\t': out += "\\t"; break;
        case '\r': out += "\\r"; break;
        default:
          if (c < 0x20) out += fmt::format("\\u{:04x}", c);
          else out += static_cast<char>(c);
      }
    }
    return out + "\"";
  }

 private:
  void separate() {
    if (after_key_) return;
    if (!first_.empty() && !first_.back()) text_ += ",";
    if (!first_.empty()) {
      text_ += "\n" + std::string(2 * first_.size(), ' ');
      first_.back() = false;
    }
  }
  JsonWriter& raw(const std::string& v) {
    separate();
    after_key_ = false;
    text_ += v;
    return *this;
  }
  void open(char c) {
    separate();
    after_key_ = false;
    text_ += c;
    first_.push_back(true);
  }
  void close(char c) {
    const bool empty = first_.back();
    first_.pop_back();
    if (!empty) text_ += "\n" + std::string(2 * first_.size(), ' ');
    text_ += c;
    if (first_.empty()) text_ += "\n";
  }

  std::string text_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

}  // namespace wam::io
