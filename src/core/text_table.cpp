#include "gyrocal/core/text_table.hpp"

#include <algorithm>

namespace gyrocal {

std::string TextTable::text() const {
  std::vector<std::size_t> width(head.size());
  for (std::size_t c = 0; c < head.size(); ++c) {
    width[c] = std::max(c < min_width.size() ? min_width[c] : 0, head[c].size());
    for (const auto& row : rows) width[c] = std::max(width[c], row[c].size());
  }
  std::string s;
  auto line = [&](const std::vector<std::string>& cells) {
    s += " ";
    for (std::size_t c = 0; c < cells.size(); ++c) {
      const std::string pad(width[c] - cells[c].size(), ' ');
      s += ' ';
      s += c < left.size() && left[c] ? cells[c] + pad : pad + cells[c];
    }
    s += "\n";
  };
  line(head);
  for (const auto& row : rows) line(row);
  return s;
}

std::string TextTable::markdown() const {
  std::string s = "|";
  for (const auto& h : head) s += " " + h + " |";
  s += "\n|";
  for (std::size_t c = 0; c < head.size(); ++c) s += c < left.size() && left[c] ? " :--- |" : " ---: |";
  s += "\n";
  for (const auto& row : rows) {
    s += "|";
    for (const auto& cell : row) s += " " + cell + " |";
    s += "\n";
  }
  return s;
}

}  // namespace gyrocal
