#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fmt/format.h>
#include <optional>
#include <unordered_set>

#include "gyrocal/core/buffer.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/log/timing.hpp"

#include "csv_parse_internal.hpp"

namespace gyrocal::internal {

void sized_column(std::vector<double>& c, std::size_t n) {
  reserve_huge_pages(c, n);
  c.resize(n);
}

std::size_t count_lines(const char* p, const char* end) {
  std::size_t n = 0;
  while (p < end) {
    const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    ++n;
    if (!nl) break;
    p = nl + 1;
  }
  return n;
}

namespace {

inline bool is_space(char c) { return c == ' ' || c == '\t'; }

// Decimal numbers of up to 15 digits without an exponent ("-12.345678"), the form logs are
// written in, by Clinger's fast path (W. D. Clinger, "How to read floating point numbers
// accurately", PLDI 1990): the digits m < 10^15 and 10^k (k <= 22) are exact doubles, and one
// IEEE division rounds correctly, so the result is the one std::from_chars gives. Anything else
// (exponents, more digits, nan, inf, junk) goes to std::from_chars.
inline std::from_chars_result parse_number(const char* f, const char* end, double& out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                      1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const char* p = f;
  const bool negative = p < end && *p == '-';
  if (negative) ++p;
  std::uint64_t m = 0;
  int digits = 0, fraction = 0;
  while (p < end && static_cast<unsigned>(*p - '0') < 10) {
    m = m * 10 + static_cast<unsigned>(*p - '0');
    ++p;
    ++digits;
  }
  if (p < end && *p == '.') {
    ++p;
    while (p < end && static_cast<unsigned>(*p - '0') < 10) {
      m = m * 10 + static_cast<unsigned>(*p - '0');
      ++p;
      ++digits;
      ++fraction;
    }
  }
  const bool exponent_or_letter = p < end && ((*p | 0x20) >= 'a' && (*p | 0x20) <= 'z');
  if (digits == 0 || digits > 15 || exponent_or_letter) {
    auto r = std::from_chars(f, end, out);
    if (r.ec == std::errc::result_out_of_range) {
      // Underflow reads as the nearest double (0 or a subnormal) as in parse_finite; overflow stays refused.
      const char* e = f;
      while (e < end && *e != ',' && *e != '\n' && *e != '\r' && !is_space(*e)) ++e;
      if (const std::optional<double> v = parse_finite(std::string_view(f, static_cast<std::size_t>(e - f)))) {
        out = *v;
        r = {e, std::errc()};
      }
    }
    return r;
  }
  const double v = static_cast<double>(m) / kPow10[fraction];
  out = negative ? -v : v;
  return {p, std::errc()};
}

std::string field_text(const char* f, const char* line_end) {
  const char* e = f;
  while (e < line_end && *e != ',') ++e;
  std::string text(f, e);
  while (!text.empty() && is_space(text.back())) text.pop_back();
  return clipped(text);
}

}  // namespace

void parse_lines(const char* p,
                 const char* end,
                 const Layout& layout,
                 std::size_t first_line,
                 Part& part,
                 double& last_t,
                 const std::function<void(double)>* progress) {
  const char* const begin = p;
  const std::size_t ncols = layout.ncols;
  double* const* dest = part.dest.data();
  std::size_t line = first_line;
  std::size_t last_row_line = static_cast<std::size_t>(-2);
  std::size_t row = 0;
  auto fail = [&](std::string message) { part.error = {true, line, std::move(message)}; };
  // End of the line starting at `from` (before "\r\n" or "\n"): for the rare paths only.
  auto line_end_of = [end](const char* from) {
    const char* e = static_cast<const char*>(std::memchr(from, '\n', static_cast<std::size_t>(end - from)));
    if (!e) e = end;
    if (e > from && e[-1] == '\r') --e;
    return e;
  };
  while (p < end) {
    const char* q = line_text(p, end);
    if (!is_row_text(q, end)) {  // blank or comment line
      const char* nl = static_cast<const char*>(std::memchr(q, '\n', static_cast<std::size_t>(end - q)));
      ++line;
      p = nl ? nl + 1 : end;
      continue;
    }
    if (line != last_row_line + 1) part.marks.emplace_back(row, line);
    // The fields are parsed in place: from_chars stops at the separator, so a data line is read
    // once, without first searching for its end.
    const char* f = p;
    const char* next = end;
    for (std::size_t c = 0; c < ncols; ++c) {
      while (f < end && is_space(*f)) ++f;
      const char* number_start = f;
      if (f < end && *f == '+' && !(f + 1 < end && (f[1] == '-' || f[1] == '+'))) ++f;
      double v = 0;
      const auto result = parse_number(f, end, v);
      const char* after = result.ptr;
      while (after < end && is_space(*after)) ++after;
      bool at_separator;
      if (c + 1 < ncols) {
        at_separator = after < end && *after == ',';
      } else {
        at_separator = after == end || *after == '\n' || (*after == '\r' && (after + 1 == end || after[1] == '\n'));
        next = after == end ? end : after + (*after == '\r' ? 2 : 1);
        if (next > end) next = end;
      }
      if (result.ec != std::errc() || !at_separator) {
        const char* line_end = line_end_of(p);
        const std::size_t found_fields = 1 + static_cast<std::size_t>(std::count(p, line_end, ','));
        if (found_fields != ncols) {
          fail("expected " + std::to_string(ncols) + " fields (" + layout.header_text + "), found " +
               std::to_string(found_fields) + (found_fields < ncols ? " (a truncated line?)" : ""));
        } else {
          const std::string text = field_text(number_start, line_end);
          fail("column '" + layout.names[c] + "': expected a number, found " +
               (text.empty() ? std::string("an empty field") : "'" + text + "'"));
        }
        part.rows = row;
        return;
      }
      if (!std::isfinite(v)) {
        fail("column '" + layout.names[c] + "': expected a finite number, found '" +
             field_text(number_start, line_end_of(p)) + "'");
        part.rows = row;
        return;
      }
      dest[c][row] = v;
      f = after + 1;
    }
    if (layout.t >= 0) {
      const double t = dest[layout.t][row];
      if (!std::isnan(last_t) && !(t > last_t)) {
        fail(time_goes_back(t, last_t));
        part.rows = row;
        return;
      }
      last_t = t;
    }
    last_row_line = line;
    ++row;
    if (progress && (row & 0xffff) == 0)
      (*progress)(static_cast<double>(next - begin) / static_cast<double>(end - begin));
    ++line;
    p = next;
  }
  part.lines = line - first_line;
  part.rows = row;
}

namespace {

// Where t, gx, gy, gz (and ax, ay, az, temp) are among the names; a missing one refused.
Layout make_layout(std::vector<std::string>& names,
                   const std::string& source,
                   std::size_t line,
                   const LogReadOptions& options,
                   std::string_view shown) {
  Layout layout;
  layout.ncols = names.size();
  for (std::size_t i = 0; i < names.size(); ++i) {
    const int k = static_cast<int>(i);
    const std::string& n = names[i];
    if (n == "t") layout.t = k;
    if (n == "gx" || n == "gy" || n == "gz") layout.gyro[static_cast<std::size_t>(n[1] - 'x')] = k;
    if (n == "ax" || n == "ay" || n == "az") layout.accel[static_cast<std::size_t>(n[1] - 'x')] = k;
    if (n == "temp") layout.temp = k;
  }
  std::string missing;
  if (layout.t < 0 && options.rate_hz == 0) missing += " t";
  if (layout.gyro[0] < 0) missing += " gx";
  if (layout.gyro[1] < 0) missing += " gy";
  if (layout.gyro[2] < 0) missing += " gz";
  if (!missing.empty())
    throw_at(source, line,
             "header: missing column(s)" + missing + ": a log needs t (s, or --rate-hz) and gx,gy,gz (deg/s), found '" +
                 clipped(shown, 80) + "'");
  if (options.temp_lsb_per_c > 0 && layout.temp < 0)
    throw_usage("--temp-lsb-per-c: the log has no temp column to read as counts");
  for (std::size_t i = 0; i < names.size(); ++i) layout.header_text += (i ? "," : "") + names[i];
  layout.names = names;
  if (layout.t < 0) {
    layout.time_from_rate = true;
    names.push_back("t");
  }
  return layout;
}

// The names of one header line.
std::vector<std::string> header_names(std::string_view l, const std::string& source, std::size_t line) {
  std::vector<std::string> names;
  std::unordered_set<std::string> seen;  // linear in the number of columns
  std::size_t start = 0;
  while (true) {
    std::size_t comma = l.find(',', start);
    std::string_view name = l.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    const std::size_t b = name.find_first_not_of(" \t\"");
    const std::size_t e = name.find_last_not_of(" \t\"");
    std::string n = b == std::string_view::npos ? std::string() : std::string(name.substr(b, e - b + 1));
    if (n.empty()) throw_at(source, line, "header: column " + std::to_string(names.size() + 1) + " has no name");
    if (!seen.insert(n).second) throw_at(source, line, "header: column '" + clipped(n) + "' appears twice");
    names.push_back(std::move(n));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return names;
}

}  // namespace

Layout parse_header(std::string_view text,
                    const std::string& source,
                    const LogReadOptions& options,
                    std::vector<std::string>& names,
                    std::size_t& body_offset,
                    std::size_t& header_line) {
  // A UTF-8 byte order mark (spreadsheets write one) is skipped, as JSON readers do.
  std::size_t pos = text.starts_with("\xef\xbb\xbf") ? 3 : 0;
  std::size_t line = 1;
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view l = text.substr(pos, eol - pos);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    std::size_t first = l.find_first_not_of(" \t");
    if (first != std::string_view::npos && l[first] != '#') {
      if (!options.columns.empty()) {
        // The first row is data: a header where numbers should be is a file read wrongly.
        const char c = l[first];
        if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.'))
          throw_at(source, line,
                   "the first row is '" + clipped(l, 40) +
                       "', not numbers: the file has a header row of its own; leave out --columns");
        names = options.columns;
        const Layout layout = make_layout(names, source, line, options, "--columns");
        body_offset = pos;
        header_line = line - 1;
        return layout;
      }
      if (const char c = l[first]; std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+')
        throw_at(source, line,
                 "the first row is '" + clipped(l, 40) +
                     "', numbers where the header should be: name the columns of a file without a header row with "
                     "--columns (and give --rate-hz when it has no t column)");
      names = header_names(l, source, line);
      const Layout layout = make_layout(names, source, line, options, l);
      body_offset = eol < text.size() ? eol + 1 : text.size();
      header_line = line;
      return layout;
    }
    pos = eol + 1;
    ++line;
  }
  throw_at(source, 0, "no header row: expected a line such as t,gx,gy,gz,wx,wy,wz");
}

void scale_columns(RateLog& block, const Layout& layout, const LogReadOptions& o, std::size_t first_row) {
  std::vector<std::vector<double>>& columns = block.columns;
  const double lsb_per_dps = o.gyro_lsb_per_dps;
  const double accel_lsb_per_g = o.accel_lsb_per_g;
  if (lsb_per_dps != 0) {  // not given: gx,gy,gz are deg/s
    if (!(lsb_per_dps > 0) || !std::isfinite(lsb_per_dps))
      throw_usage("--lsb-per-dps: the sensitivity must be a finite number > 0 LSB/(deg/s)");
    const double k = 1.0 / lsb_per_dps;
    for (int g : layout.gyro)
      for (double& v : columns[static_cast<std::size_t>(g)]) v *= k;
  }
  if (o.gyro_dps_per_unit > 0)
    for (int g : layout.gyro)
      for (double& v : columns[static_cast<std::size_t>(g)]) v *= o.gyro_dps_per_unit;
  if (accel_lsb_per_g != 0) {  // not given: ax,ay,az are m/s^2
    if (!(accel_lsb_per_g > 0) || !std::isfinite(accel_lsb_per_g))
      throw_usage("--accel-lsb-per-g: the sensitivity must be a finite number > 0 LSB/g");
    for (int a : layout.accel)
      if (a < 0) throw_usage("--accel-lsb-per-g: the log has no ax,ay,az columns to read as counts");
    const double k = kStandardGravity / accel_lsb_per_g;
    for (int a : layout.accel)
      for (double& v : columns[static_cast<std::size_t>(a)]) v *= k;
  }
  if (o.temp_lsb_per_c > 0)
    for (double& v : columns[static_cast<std::size_t>(layout.temp)]) v = v / o.temp_lsb_per_c + o.temp_offset_c;
  if (layout.time_from_rate) {
    const std::size_t n = columns.empty() ? 0 : columns.front().size();
    columns.resize(layout.ncols + 1);
    std::vector<double>& t = columns.back();
    t.resize(n);
    for (std::size_t r = 0; r < n; ++r) t[r] = static_cast<double>(first_row + r) / o.rate_hz;
  }
}

void refuse_long_line(const std::string& source, std::string_view text, std::size_t line_start, std::size_t line) {
  if (line == 0)
    line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<long>(line_start), '\n'));
  throw_at(source, line,
           fmt::format("more than {} MiB without a line break: expected a CSV log of lines of numbers (is this a log?)",
                       kMaxLineBytes >> 20));
}

}  // namespace gyrocal::internal
