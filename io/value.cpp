#include "io/value.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io/result_table.hpp"

namespace wam::io {

std::string value_text(const Value& value) {
  return std::visit(
      [](const auto& v) -> std::string {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::string>) return v;
        else if constexpr (std::is_same_v<T, bool>) return v ? "true" : "false";
        else if constexpr (std::is_same_v<T, double>) return format_number(v);
        else if constexpr (std::is_same_v<T, std::vector<double>>) {
          if (v.empty()) return "none";
          std::vector<std::string> items;
          for (double x : v) items.push_back(format_number(x));
          return fmt::format("{}", fmt::join(items, ", "));
        } else if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint64_t>) {
          return std::to_string(v);
        } else {
          return v.empty() ? "none" : fmt::format("{}", fmt::join(v, ", "));
        }
      },
      value);
}

}  // namespace wam::io
