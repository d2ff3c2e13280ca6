#include "cli/text_table.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "io/printable_text.hpp"

namespace wam::cli {

namespace {
// Cells hold names from the dumps: one line each, whatever bytes the names hold.
std::vector<std::string> printable_cells(std::vector<std::string> cells) {
  for (auto& cell : cells) cell = io::printable(cell);
  return cells;
}
std::string markdown_cell(const std::string& cell) {
  std::string text;
  for (char c : cell) text += c == '|' ? std::string("\\|") : std::string(1, c);
  return text;
}
}  // namespace

TextTable::TextTable(std::vector<std::string> header, std::vector<bool> right_aligned)
    : header_(printable_cells(std::move(header))), right_(std::move(right_aligned)) {
  right_.resize(header_.size(), false);
}

void TextTable::add_row(std::vector<std::string> cells) {
  cells.resize(header_.size());
  rows_.push_back(printable_cells(std::move(cells)));
}

std::vector<std::size_t> TextTable::widths() const {
  std::vector<std::size_t> widths;
  for (const auto& h : header_) widths.push_back(h.size());
  for (const auto& row : rows_)
    for (std::size_t i = 0; i < row.size(); ++i) widths[i] = std::max(widths[i], row[i].size());
  return widths;
}

std::string TextTable::plain() const {
  const auto w = widths();
  auto line = [&](const std::vector<std::string>& cells) {
    std::string text;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i) text += "  ";
      text += right_[i] ? fmt::format("{:>{}}", cells[i], w[i]) : fmt::format("{:<{}}", cells[i], w[i]);
    }
    while (!text.empty() && text.back() == ' ') text.pop_back();
    return text + "\n";
  };
  std::string text = line(header_);
  std::vector<std::string> rule;
  for (auto width : w) rule.push_back(std::string(width, '-'));
  text += line(rule);
  for (const auto& row : rows_) text += line(row);
  return text;
}

std::string TextTable::markdown() const {
  auto line = [](const std::vector<std::string>& cells) {
    std::string text = "|";
    for (const auto& cell : cells) text += " " + markdown_cell(cell) + " |";
    return text + "\n";
  };
  std::string text = line(header_);
  std::string rule = "|";
  for (bool right : right_) rule += right ? " ---: |" : " --- |";
  text += rule + "\n";
  for (const auto& row : rows_) text += line(row);
  return text;
}

}  // namespace wam::cli
