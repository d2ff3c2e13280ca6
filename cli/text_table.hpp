#pragma once
// An aligned plain-text or Markdown table for stdout.
#include <string>
#include <vector>

namespace wam::cli {

class TextTable {
 public:
  explicit TextTable(std::vector<std::string> header, std::vector<bool> right_aligned = {});
  void add_row(std::vector<std::string> cells);
  std::string plain() const;
  std::string markdown() const;
  std::string render(bool as_markdown) const { return as_markdown ? markdown() : plain(); }

 private:
  std::vector<std::size_t> widths() const;
  std::vector<std::string> header_;
  std::vector<bool> right_;
  std::vector<std::vector<std::string>> rows_;
};

}  // namespace wam::cli
