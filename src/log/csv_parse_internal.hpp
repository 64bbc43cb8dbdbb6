// The CSV log parser shared by the whole-file reader and the streaming one: the header's layout,
// and the parse of a run of complete lines into columns (Clinger's fast path for decimals).
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gyrocal/log/log.hpp"

namespace gyrocal::internal {

struct Layout {
  std::size_t ncols = 0;
  int t = -1;
  std::array<int, 3> gyro = {-1, -1, -1};
  std::array<int, 3> accel = {-1, -1, -1};  // ax, ay, az when present
  int temp = -1;
  bool time_from_rate = false;  // no t column: t is appended after the parsed ones, from the row
  std::string header_text;      // for "expected N fields (t,gx,...)"
  std::vector<std::string> names;
};

struct ParseError {
  bool set = false;
  std::size_t line = 0;  // relative to the part's first line
  std::string message;
};

// Where one run of parse_lines writes: column c of row r goes to dest[c][r], r < capacity.
struct Part {
  std::vector<double*> dest;
  std::size_t capacity = 0;
  std::size_t rows = 0;
  std::vector<std::pair<std::size_t, std::size_t>> marks;  // (row, line), relative
  std::size_t lines = 0;                                   // newline-terminated lines consumed
  ParseError error;
};

// A column of n values, its memory asking for transparent huge pages.
void sized_column(std::vector<double>& c, std::size_t n);

// Lines in [p, end), counting a last line without a newline: an upper bound on the data rows.
std::size_t count_lines(const char* p, const char* end);

// Parses the complete lines of [p, end). Line numbers in the result are relative to `first_line`.
// `last_t` carries the previous time value across calls (NaN when none).
void parse_lines(const char* p,
                 const char* end,
                 const Layout& layout,
                 std::size_t first_line,
                 Part& part,
                 double& last_t,
                 const std::function<void(double)>* progress = nullptr);

// The header row (after comments and blank lines), or options.columns for a file without one:
// the columns and where t, gx, gy, gz are. names gets the log's names (t last when it comes from
// options.rate_hz); body_offset and header_line where the rows start (header_line: the line before).
Layout parse_header(std::string_view text,
                    const std::string& source,
                    const LogReadOptions& options,
                    std::vector<std::string>& names,
                    std::size_t& body_offset,
                    std::size_t& header_line);

// The longest line a log may have (a header of a million columns fits): a stream with no line break in it (/dev/zero, a
// binary file that is none of the formats) is refused once this much has come, not read on without bound.
inline constexpr std::size_t kMaxLineBytes = std::size_t(16) << 20;

// Where a line's text starts: past its leading spaces and tabs (at most to end).
inline const char* line_text(const char* p, const char* end) {
  while (p < end && (*p == ' ' || *p == '\t')) ++p;
  return p;
}
// Whether the line whose text starts at q (line_text) is a row: not blank, not a comment.
inline bool is_row_text(const char* q, const char* end) { return !(q == end || *q == '\n' || *q == '\r' || *q == '#'); }
// Refuses the line that starts at text[line_start], the file's line `line` (0: counted from the
// start of text, its line 1).
[[noreturn]] void refuse_long_line(const std::string& source,
                                   std::string_view text,
                                   std::size_t line_start,
                                   std::size_t line = 0);

// Parses the whole lines of [begin, end) into out's columns (which it sizes; out holds no rows
// before), in `threads` parts at line boundaries, each straight into its place. first_line is the
// file line of begin; last_t carries the previous row's time in and this text's last one out.
// Returns the lines consumed.
std::size_t parse_body(const char* begin,
                       const char* end,
                       const Layout& layout,
                       unsigned threads,
                       const std::string& source,
                       std::size_t first_line,
                       double& last_t,
                       RateLog& out,
                       const std::function<void(double)>* progress);

// Raw counts and other units to gyrocal's: gx, gy, gz by gyro_lsb_per_dps or gyro_dps_per_unit,
// ax, ay, az by accel_lsb_per_g (to m/s^2), temp by temp_lsb_per_c and temp_offset_c. Then, for a
// log without t, the t column appended: (first_row + r) / rate_hz.
void scale_columns(RateLog& block, const Layout& layout, const LogReadOptions& options, std::size_t first_row);

}  // namespace gyrocal::internal
