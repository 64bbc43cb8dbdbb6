#include "gyrocal/log/log.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "gyrocal/core/buffer.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/parallel.hpp"

namespace gyrocal {

int RateLog::index(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

const std::vector<double>& RateLog::column(std::string_view name) const {
  const int i = index(name);
  if (i < 0) throw_at(source, 0, "the log has no column '" + std::string(name) + "'");
  return columns[static_cast<std::size_t>(i)];
}

std::vector<double>& RateLog::column(std::string_view name) {
  return const_cast<std::vector<double>&>(static_cast<const RateLog&>(*this).column(name));
}

const std::vector<double>& RateLog::raw_dps(int axis) const {
  static const char* const names[] = {"gx", "gy", "gz"};
  return column(names[axis]);
}

const std::vector<double>& RateLog::true_dps(int axis) const {
  static const char* const names[] = {"wx", "wy", "wz"};
  return column(names[axis]);
}

std::size_t RateLog::line_of(std::size_t row) const {
  if (line_marks.empty()) return 0;
  auto it = std::upper_bound(line_marks.begin(), line_marks.end(), row,
                             [](std::size_t r, const auto& mark) { return r < mark.first; });
  if (it == line_marks.begin()) return 0;
  --it;
  return it->second + (row - it->first);
}

void RateLog::add_column(std::string name, std::vector<double> values) {
  names.push_back(std::move(name));
  columns.push_back(std::move(values));
}

namespace {

struct Layout {
  std::size_t ncols = 0;
  int t = -1;
  std::array<int, 3> gyro = {-1, -1, -1};
  std::string header_text;  // for "expected N fields (t,gx,...)"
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

// A column of n values, its memory asking for transparent huge pages (io.hpp).
void sized_column(std::vector<double>& c, std::size_t n) {
  reserve_huge_pages(c, n);
  c.resize(n);
}

// Lines in [p, end), counting a last line without a newline: an upper bound on the data rows.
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
  if (digits == 0 || digits > 15 || exponent_or_letter) return std::from_chars(f, end, out);
  const double v = static_cast<double>(m) / kPow10[fraction];
  out = negative ? -v : v;
  return {p, std::errc()};
}

std::string field_text(const char* f, const char* line_end) {
  const char* e = f;
  while (e < line_end && *e != ',') ++e;
  std::string text(f, e);
  while (!text.empty() && is_space(text.back())) text.pop_back();
  if (text.size() > 40) text = text.substr(0, 40) + "...";
  return text;
}

// Parses the complete lines of [p, end). Line numbers in the result are relative to `first_line`.
// `last_t` carries the previous time value across calls (NaN when none).
void parse_lines(const char* p,
                 const char* end,
                 const Layout& layout,
                 std::size_t first_line,
                 Part& part,
                 double& last_t,
                 const std::function<void(double)>* progress = nullptr) {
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
    const char* q = p;
    while (q < end && is_space(*q)) ++q;
    if (q == end || *q == '\n' || *q == '\r' || *q == '#') {  // blank or comment line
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
      if (f < end && *f == '+') ++f;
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
    const double t = dest[layout.t][row];
    if (!std::isnan(last_t) && !(t > last_t)) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "time goes back or repeats (t = %.9g s after %.9g s): expected t to increase", t,
                    last_t);
      fail(buf);
      part.rows = row;
      return;
    }
    last_t = t;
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

Layout parse_header(std::string_view text,
                    const std::string& source,
                    std::vector<std::string>& names,
                    std::size_t& body_offset,
                    std::size_t& header_line) {
  std::size_t pos = 0;
  std::size_t line = 1;
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view l = text.substr(pos, eol - pos);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    std::size_t first = l.find_first_not_of(" \t");
    if (first != std::string_view::npos && l[first] != '#') {
      Layout layout;
      std::size_t start = 0;
      while (true) {
        std::size_t comma = l.find(',', start);
        std::string_view name =
            l.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
        const std::size_t b = name.find_first_not_of(" \t\"");
        const std::size_t e = name.find_last_not_of(" \t\"");
        std::string n = b == std::string_view::npos ? std::string() : std::string(name.substr(b, e - b + 1));
        if (n.empty()) throw_at(source, line, "header: column " + std::to_string(names.size() + 1) + " has no name");
        for (const auto& existing : names)
          if (existing == n) throw_at(source, line, "header: column '" + n + "' appears twice");
        names.push_back(n);
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
      layout.ncols = names.size();
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (names[i] == "t") layout.t = static_cast<int>(i);
        if (names[i] == "gx") layout.gyro[0] = static_cast<int>(i);
        if (names[i] == "gy") layout.gyro[1] = static_cast<int>(i);
        if (names[i] == "gz") layout.gyro[2] = static_cast<int>(i);
      }
      std::string missing;
      if (layout.t < 0) missing += " t";
      if (layout.gyro[0] < 0) missing += " gx";
      if (layout.gyro[1] < 0) missing += " gy";
      if (layout.gyro[2] < 0) missing += " gz";
      if (!missing.empty())
        throw_at(source, line,
                 "header: missing column(s)" + missing + ": a log needs t (s) and gx,gy,gz (deg/s), found '" +
                     std::string(l) + "'");
      for (std::size_t i = 0; i < names.size(); ++i) layout.header_text += (i ? "," : "") + names[i];
      layout.names = names;
      body_offset = eol < text.size() ? eol + 1 : text.size();
      header_line = line;
      return layout;
    }
    pos = eol + 1;
    ++line;
  }
  throw_at(source, 0, "no header row: expected a line such as t,gx,gy,gz,wx,wy,wz");
}

void scale_gyro(std::vector<std::vector<double>>& columns, const Layout& layout, double lsb_per_dps) {
  if (!(lsb_per_dps > 0)) return;
  const double k = 1.0 / lsb_per_dps;
  for (int g : layout.gyro)
    for (double& v : columns[static_cast<std::size_t>(g)]) v *= k;
}

}  // namespace

RateLog parse_log(std::string_view text, const std::string& source, const LogReadOptions& options) {
  RateLog log;
  log.source = source;
  std::size_t body = 0, header_line = 0;
  const Layout layout = parse_header(text, source, log.names, body, header_line);
  const char* begin = text.data() + body;
  const char* end = text.data() + text.size();

  unsigned threads = thread_count(options.threads);
  const std::size_t bytes = static_cast<std::size_t>(end - begin);
  if (bytes < (std::size_t(4) << 20)) threads = 1;
  std::vector<const char*> cuts{begin};
  for (unsigned k = 1; k < threads; ++k) {
    const char* guess = begin + bytes * k / threads;
    if (guess <= cuts.back()) continue;
    const char* nl = static_cast<const char*>(std::memchr(guess, '\n', static_cast<std::size_t>(end - guess)));
    if (!nl) break;
    cuts.push_back(nl + 1);
  }
  cuts.push_back(end);
  const std::size_t nparts = cuts.size() - 1;
  auto run_parts = [&](const std::function<void(std::size_t)>& job) {
    parallel_for(nparts, static_cast<unsigned>(nparts), job);
  };
  // First the lines of each part, so that every part parses straight into its place in the
  // columns: one allocation, no copies.
  std::vector<std::size_t> bound(nparts), offset(nparts + 1, 0);
  run_parts([&](std::size_t k) { bound[k] = count_lines(cuts[k], cuts[k + 1]); });
  for (std::size_t k = 0; k < nparts; ++k) offset[k + 1] = offset[k] + bound[k];
  log.columns.assign(layout.ncols, {});
  for (auto& c : log.columns) sized_column(c, offset[nparts]);
  std::vector<Part> parts(nparts);
  std::vector<double> first_t(nparts, NAN);
  run_parts([&](std::size_t k) {
    Part& part = parts[k];
    for (auto& c : log.columns) part.dest.push_back(c.data() + offset[k]);
    part.capacity = bound[k];
    double last_t = NAN;
    // The first part reports progress for all: the parts are of equal size and run together.
    parse_lines(cuts[k], cuts[k + 1], layout, 0, part, last_t,
                k == 0 && options.progress ? &options.progress : nullptr);
    if (part.rows > 0) first_t[k] = part.dest[static_cast<std::size_t>(layout.t)][0];
  });
  // Part k starts on the line after the header plus the lines of the parts before it.
  std::size_t line = header_line + 1;
  std::size_t rows = 0;
  double last_t = NAN;
  for (std::size_t k = 0; k < nparts; ++k) {
    Part& part = parts[k];
    if (part.error.set) throw_at(source, line + part.error.line, part.error.message);
    if (!std::isnan(first_t[k]) && !std::isnan(last_t) && !(first_t[k] > last_t)) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "time goes back or repeats (t = %.9g s after %.9g s): expected t to increase",
                    first_t[k], last_t);
      throw_at(source, line + part.marks.front().second, buf);
    }
    for (auto& [r, l] : part.marks) log.line_marks.emplace_back(rows + r, line + l);
    // Comment and blank lines leave a gap after a part's rows: close it.
    if (rows != offset[k])
      for (auto& c : log.columns) std::memmove(c.data() + rows, c.data() + offset[k], part.rows * sizeof(double));
    if (part.rows) last_t = log.columns[static_cast<std::size_t>(layout.t)][rows + part.rows - 1];
    rows += part.rows;
    line += part.lines;
  }
  for (auto& c : log.columns) c.resize(rows);
  if (rows == 0) throw_at(source, 0, "no data rows after the header");
  scale_gyro(log.columns, layout, options.gyro_lsb_per_dps);
  return log;
}

RateLog read_log(const std::string& path, const LogReadOptions& options) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw_at(path, 0, std::string("cannot open for reading: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size == 0) {
    ::close(fd);
    if (S_ISREG(st.st_mode) && st.st_size == 0)
      throw_at(path, 0, "empty file: expected a header row such as t,gx,gy,gz");
    const std::string text = read_text_file(path);
    return parse_log(text, path, options);
  }
  const std::size_t size = static_cast<std::size_t>(st.st_size);
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
  ::close(fd);
  if (map == MAP_FAILED) return parse_log(read_text_file(path), path, options);
  struct Unmap {
    void* p;
    std::size_t n;
    ~Unmap() { ::munmap(p, n); }
  } unmap{map, size};
  return parse_log(std::string_view(static_cast<const char*>(map), size), path, options);
}

struct LogReader::State {
  std::string path;
  LogReadOptions options;
  std::FILE* file = nullptr;
  std::string buffer;
  std::size_t pos = 0;  // first unparsed byte of buffer
  bool eof = false;
  std::size_t line = 0;  // line number of buffer[pos]
  std::vector<std::string> names;
  Layout layout;
  double last_t = NAN;
  std::size_t bytes_read = 0;
  std::size_t file_size = 0;
  std::size_t rows = 0;

  bool fill(std::size_t want) {
    if (eof) return false;
    if (pos > 0) {
      buffer.erase(0, pos);
      pos = 0;
    }
    const std::size_t old = buffer.size();
    buffer.resize(old + want);
    const std::size_t n = std::fread(buffer.data() + old, 1, want, file);
    buffer.resize(old + n);
    bytes_read += n;
    if (n < want) {
      if (std::ferror(file)) throw_at(path, 0, "read error");
      eof = true;
    }
    return n > 0;
  }
};

LogReader::LogReader(const std::string& path, const LogReadOptions& options) : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.path = path;
  s.options = options;
  s.file = std::fopen(path.c_str(), "rb");
  if (!s.file) throw_at(path, 0, std::string("cannot open for reading: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(::fileno(s.file), &st) == 0 && S_ISREG(st.st_mode)) s.file_size = static_cast<std::size_t>(st.st_size);
  // Read until the header row is complete.
  std::size_t body = 0, header_line = 0;
  while (true) {
    s.fill(1 << 16);
    const std::string_view text(s.buffer);
    bool complete = s.eof;
    if (!complete) {
      // The header is complete once a non-comment line ends with a newline.
      std::size_t p = 0;
      while (p < text.size()) {
        const std::size_t eol = text.find('\n', p);
        if (eol == std::string_view::npos) break;
        const std::size_t first = text.find_first_not_of(" \t\r", p);
        if (first < eol && text[first] != '#') {
          complete = true;
          break;
        }
        p = eol + 1;
      }
    }
    if (complete) break;
  }
  if (s.buffer.empty()) throw_at(path, 0, "empty file: expected a header row such as t,gx,gy,gz");
  s.layout = parse_header(s.buffer, path, s.names, body, header_line);
  s.pos = body;
  s.line = header_line + 1;
}

LogReader::~LogReader() {
  if (state_ && state_->file) std::fclose(state_->file);
}

const std::vector<std::string>& LogReader::names() const { return state_->names; }
std::size_t LogReader::bytes_read() const { return state_->bytes_read; }
std::size_t LogReader::file_size() const { return state_->file_size; }

bool LogReader::next(RateLog& block) {
  State& s = *state_;
  block.source = s.path;
  block.names = s.names;
  block.columns.resize(s.layout.ncols);
  for (auto& c : block.columns) c.clear();
  block.line_marks.clear();
  constexpr std::size_t chunk = 1 << 20;
  while (true) {
    const std::size_t available = s.buffer.size() - s.pos;
    if (available < chunk && !s.eof) s.fill(chunk);
    const char* begin = s.buffer.data() + s.pos;
    const char* end = s.buffer.data() + s.buffer.size();
    if (begin == end) return false;
    const char* stop = end;
    if (!s.eof) {
      const char* nl = static_cast<const char*>(::memrchr(begin, '\n', static_cast<std::size_t>(end - begin)));
      if (!nl) {
        if (s.fill(chunk)) continue;  // one very long line: read more
        stop = end;
      } else {
        stop = nl + 1;
      }
    }
    const std::size_t bound = count_lines(begin, stop);
    Part part;
    for (auto& c : block.columns) {
      c.resize(bound);
      part.dest.push_back(c.data());
    }
    part.capacity = bound;
    parse_lines(begin, stop, s.layout, 0, part, s.last_t);
    if (part.error.set) throw_at(s.path, s.line + part.error.line, part.error.message);
    for (auto& [r, l] : part.marks) block.line_marks.emplace_back(r, s.line + l);
    for (auto& c : block.columns) c.resize(part.rows);
    s.line += part.lines;
    s.pos = static_cast<std::size_t>(stop - s.buffer.data());
    const std::size_t n = block.columns[0].size();
    if (n == 0 && s.pos == s.buffer.size() && s.eof) return false;
    if (n == 0) continue;  // only comments in this chunk
    s.rows += n;
    scale_gyro(block.columns, s.layout, s.options.gyro_lsb_per_dps);
    return true;
  }
}

void append_csv_header(std::string& out, const std::vector<std::string>& names) {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out.push_back(',');
    out += names[i];
  }
  out.push_back('\n');
}

void append_csv_rows(std::string& out, const RateLog& log, std::size_t first, std::size_t last) {
  const std::size_t ncols = log.columns.size();
  for (std::size_t r = first; r < last; ++r) {
    for (std::size_t c = 0; c < ncols; ++c) {
      append_csv_number(out, log.columns[c][r]);
      out.push_back(c + 1 < ncols ? ',' : '\n');
    }
  }
}

LogWriter::LogWriter(const std::string& path, std::vector<std::string> names, const std::string& comment)
    : file_(path), names_(std::move(names)) {
  std::string head;
  if (!comment.empty()) {
    std::size_t start = 0;
    while (start <= comment.size()) {
      std::size_t nl = comment.find('\n', start);
      if (nl == std::string::npos) nl = comment.size();
      head += "# " + comment.substr(start, nl - start) + "\n";
      start = nl + 1;
    }
  }
  append_csv_header(head, names_);
  file_.write(head);
}

void LogWriter::write(const RateLog& log) {
  if (log.names != names_) throw Error("LogWriter: a block's columns differ from the file's");
  // Format blocks of rows on all cores, write them in order: same bytes whatever the thread count.
  const std::size_t rows = log.rows();
  const std::size_t block = 1 << 15;
  const unsigned threads = thread_count();
  texts_.resize(threads);
  for (std::size_t base = 0; base < rows; base += block * threads) {
    auto format = [&](unsigned k) {
      const std::size_t a = std::min(rows, base + k * block), b = std::min(rows, a + block);
      texts_[k].clear();
      append_csv_rows(texts_[k], log, a, b);
    };
    const std::size_t count = std::min<std::size_t>(threads, (rows - base + block - 1) / block);
    parallel_for(count, threads, [&](std::size_t k) { format(static_cast<unsigned>(k)); });
    for (std::size_t k = 0; k < count; ++k) file_.write(texts_[k]);
  }
  rows_ += rows;
}

void LogWriter::commit() { file_.commit(); }

void write_log(const std::string& path, const RateLog& log, const std::string& comment) {
  LogWriter writer(path, log.names, comment);
  writer.write(log);
  writer.commit();
}

}  // namespace gyrocal
