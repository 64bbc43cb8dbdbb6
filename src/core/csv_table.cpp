#include "gyrocal/core/csv_table.hpp"

#include <charconv>
#include <cmath>
#include <unordered_set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

namespace gyrocal {

namespace {

std::string_view trimmed(std::string_view s) {
  const std::size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

}  // namespace

std::optional<std::size_t> CsvTable::find(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return i;
  return std::nullopt;
}

std::size_t CsvTable::column(std::string_view name, std::string_view what_has) const {
  if (const auto i = find(name)) return *i;
  throw_at(source, header_line, "header: missing column '" + std::string(name) + "'" + std::string(what_has));
}

double CsvTable::number(const Row& row, std::size_t column) const {
  const std::string& f = row.fields[column];
  const std::optional<double> v = parse_finite(f);
  if (!v)
    throw_at(source, row.line,
             "column '" + clipped(names[column]) + "': expected a finite number, found '" + clipped(f) + "'");
  return *v;
}

CsvTable parse_csv_table(std::string_view text, const std::string& source) {
  CsvTable table;
  table.source = source;
  std::size_t line_no = 0;
  text = without_bom(text);
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string_view content = trimmed(line);
    if (content.empty() || content[0] == '#') continue;
    std::vector<std::string> fields;
    for (std::size_t start = 0;;) {
      const std::size_t comma = line.find(',', start);
      fields.emplace_back(
          trimmed(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (table.names.empty()) {
      std::unordered_set<std::string_view> seen;
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (fields[i].empty()) throw_at(source, line_no, "header: column " + std::to_string(i + 1) + " has no name");
        if (!seen.insert(fields[i]).second)
          throw_at(source, line_no, "header: column '" + clipped(fields[i]) + "' appears twice");
      }
      table.names = std::move(fields);
      table.header_line = line_no;
      continue;
    }
    if (fields.size() != table.names.size())
      throw_at(source, line_no,
               "expected " + std::to_string(table.names.size()) + " fields, found " + std::to_string(fields.size()) +
                   (fields.size() < table.names.size() ? " (a truncated line?)" : ""));
    table.rows.push_back({line_no, std::move(fields)});
  }
  return table;
}

}  // namespace gyrocal
