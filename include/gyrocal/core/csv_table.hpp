// A small CSV table read whole: a header row naming the columns, then rows of fields. Blank lines
// and lines starting with '#' are skipped; fields lose the blanks and '\r' around them. For the
// small files (plateau means, the source paper's tables); logs have their own fast parser
// (log/). Errors name the source and the line.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gyrocal {

struct CsvTable {
  struct Row {
    std::size_t line = 0;  // in the text, from 1
    std::vector<std::string> fields;
  };
  std::string source;
  std::vector<std::string> names;  // empty when the text has no header row
  std::size_t header_line = 0;
  std::vector<Row> rows;

  std::optional<std::size_t> find(std::string_view name) const;
  // The column's index; otherwise a data Error at the header, "missing column 'name'" followed by
  // what_has (such as ": a plateau-means file has axis,rate_dps,...").
  std::size_t column(std::string_view name, std::string_view what_has = "") const;
  // The field as a finite number; otherwise a data Error at the row's line naming the column.
  double number(const Row& row, std::size_t column) const;
};

// Every row must have as many fields as the header (a data Error at the first that has not).
CsvTable parse_csv_table(std::string_view text, const std::string& source);

}  // namespace gyrocal
