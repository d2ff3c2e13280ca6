#include "cli/deprecated_options.hpp"

#include <fmt/format.h>
#include <set>
#include <sstream>

namespace wam::cli {
namespace {

bool has_command(const char* commands, const std::string& command) {
  std::istringstream names(commands);
  for (std::string name; names >> name;)
    if (name == command) return true;
  return false;
}

}  // namespace

std::vector<std::string> replace_renamed_options(const std::string& command, const std::vector<std::string>& args) {
  std::vector<std::string> out;
  std::set<std::string> warned;
  bool options_ended = false;
  for (const auto& arg : args) {
    options_ended = options_ended || arg == "--";
    std::string replaced = arg;
    for (const auto& renamed : kRenamedOptions) {
      if (options_ended || !has_command(renamed.commands, command)) continue;
      const std::string old_spelling = renamed.old_spelling, current = renamed.current;
      const bool long_current = current.starts_with("--");
      if (arg == old_spelling) replaced = current;
      else if (arg.starts_with(old_spelling + "=")) replaced = current + (long_current ? "=" : "") + arg.substr(old_spelling.size() + 1);
      else continue;
      if (warned.insert(old_spelling).second)
        fmt::print(stderr, "wam-separability: warning: {} {} is now {} (the old spelling will go)\n", command, old_spelling, current);
      break;
    }
    out.push_back(replaced);
  }
  return out;
}

}  // namespace wam::cli
