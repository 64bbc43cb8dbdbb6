// Reading logs: the whole file mapped and parsed on all cores, or streamed in blocks.
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fcntl.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>

#include "gyrocal/core/buffer.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/signals.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/log/timing.hpp"

#include "binary_internal.hpp"
#include "csv_parse_internal.hpp"

namespace gyrocal {

using namespace internal;  // the parser shared with nothing outside log/

namespace {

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
                       const std::function<void(double)>* progress) {
  const std::size_t bytes = static_cast<std::size_t>(end - begin);
  std::vector<const char*> cuts{begin};
  for (unsigned k = 1; k < threads; ++k) {
    const char* guess = begin + bytes * k / threads;
    if (guess <= cuts.back()) continue;
    const char* nl = static_cast<const char*>(std::memchr(guess, '\n', static_cast<std::size_t>(end - guess)));
    if (!nl || nl + 1 >= end) break;
    cuts.push_back(nl + 1);
  }
  cuts.push_back(end);
  const std::size_t nparts = cuts.size() - 1;
  // First the lines of each part, so that every part parses straight into its place in the
  // columns: one allocation, no copies.
  std::vector<std::size_t> bound(nparts), offset(nparts + 1, 0);
  parallel_for(nparts, static_cast<unsigned>(nparts),
               [&](std::size_t k) { bound[k] = count_lines(cuts[k], cuts[k + 1]); });
  for (std::size_t k = 0; k < nparts; ++k) offset[k + 1] = offset[k] + bound[k];
  out.columns.resize(layout.ncols);
  for (auto& c : out.columns) sized_column(c, offset[nparts]);
  std::vector<Part> parts(nparts);
  std::vector<double> first_t(nparts, NAN);
  parallel_for(nparts, static_cast<unsigned>(nparts), [&](std::size_t k) {
    Part& part = parts[k];
    for (auto& c : out.columns) part.dest.push_back(c.data() + offset[k]);
    part.capacity = bound[k];
    // The first part checks its first row against the text before it; each keeps its own last
    // time on its own stack (written every row, it must share no cache line with another's).
    double part_last_t = k == 0 ? last_t : NAN;
    // The first part reports progress for all: the parts are of equal size and run together.
    parse_lines(cuts[k], cuts[k + 1], layout, 0, part, part_last_t, k == 0 ? progress : nullptr);
    if (part.rows > 0) first_t[k] = part.dest[static_cast<std::size_t>(layout.t)][0];
  });
  // Part k starts on first_line plus the lines of the parts before it.
  std::size_t line = first_line;
  std::size_t rows = 0;
  for (std::size_t k = 0; k < nparts; ++k) {
    Part& part = parts[k];
    if (part.error.set) throw_at(source, line + part.error.line, part.error.message);
    if (k > 0 && !std::isnan(first_t[k]) && !std::isnan(last_t) && !(first_t[k] > last_t)) {
      throw_at(source, line + part.marks.front().second, time_goes_back(first_t[k], last_t));
    }
    for (auto& [r, l] : part.marks) out.line_marks.emplace_back(rows + r, line + l);
    // Comment and blank lines leave a gap after a part's rows: close it.
    if (rows != offset[k])
      for (auto& c : out.columns) std::memmove(c.data() + rows, c.data() + offset[k], part.rows * sizeof(double));
    if (part.rows) last_t = out.columns[static_cast<std::size_t>(layout.t)][rows + part.rows - 1];
    rows += part.rows;
    line += part.lines;
  }
  for (auto& c : out.columns) c.resize(rows);
  return line - first_line;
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
  if (static_cast<std::size_t>(end - begin) < (std::size_t(4) << 20)) threads = 1;
  double last_t = NAN;
  parse_body(begin, end, layout, threads, source, header_line + 1, last_t, log,
             options.progress ? &options.progress : nullptr);
  if (log.rows() == 0) throw_at(source, 0, "no data rows after the header");
  scale_counts(log.columns, layout, options.gyro_lsb_per_dps, options.accel_lsb_per_g);
  return log;
}

namespace {

// A binary log read whole: its stream's blocks, appended.
RateLog read_binary_log(const std::string& path, LogFormat format, const LogReadOptions& options) {
  const std::unique_ptr<ImuStream> stream = open_imu_stream(path, format, options);
  RateLog log;
  log.source = path;
  log.names = stream->names();
  log.columns.assign(log.names.size(), {});
  auto progress = [&] {
    if (options.progress && stream->file_size() > 0)
      options.progress(static_cast<double>(stream->bytes_read()) / static_cast<double>(stream->file_size()));
  };
  // Room for all the rows the file's size promises, from the first block's rows per byte (no
  // record of any of the formats is under 16 bytes).
  auto reserve = [&](std::size_t rows) {
    if (stream->bytes_read() == 0) return;
    const double per_byte = static_cast<double>(rows) / static_cast<double>(stream->bytes_read());
    const auto expected = static_cast<std::size_t>(per_byte * static_cast<double>(stream->file_size()) * 1.05) + 16;
    for (auto& c : log.columns) reserve_huge_pages(c, std::min(expected, stream->file_size() / 16 + 16));
  };
  if (stream->append_rows()) {  // the rows go straight into the log's columns
    bool first = true;
    while (stream->next(log)) {
      if (first) reserve(log.rows());
      first = false;
      progress();
    }
    return log;
  }
  RateLog block;
  bool first = true;
  while (stream->next(block)) {
    if (first) reserve(block.rows());
    first = false;
    for (std::size_t c = 0; c < log.columns.size(); ++c)
      log.columns[c].insert(log.columns[c].end(), block.columns[c].begin(), block.columns[c].end());
    progress();
  }
  return log;
}

}  // namespace

namespace {

// A stream's text, read whole, refusing a line longer than kMaxLineBytes as it comes (a log from
// /dev/zero is refused at once, not read until memory runs out).
std::string read_stream_text(InputFile& in) {
  std::string text;
  std::size_t line_start = 0;
  char buffer[1 << 16];
  std::size_t n;
  while ((n = in.read(buffer, sizeof buffer)) > 0) {
    const std::size_t before = text.size();
    text.append(buffer, n);
    const std::size_t last_nl = text.rfind('\n');
    if (last_nl != std::string::npos && last_nl >= before) line_start = last_nl + 1;
    if (text.size() - line_start > kMaxLineBytes) refuse_long_line(in.path(), text, line_start);
  }
  return text;
}

}  // namespace

namespace {

RateLog read_whole(const std::string& path, const LogReadOptions& options) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    return read_binary_log(path, LogFormat::rosbag2_folder, options);
  InputFile in(path);
  if (const LogFormat format = detect_log_format(in); format != LogFormat::csv)
    return read_binary_log(path, format, options);
  if (!in.seekable()) return parse_log(read_stream_text(in), path, options);
  if (in.size() == 0) throw_at(path, 0, "empty file: expected a header row such as t,gx,gy,gz");
  const std::size_t size = static_cast<std::size_t>(in.size());
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, in.fd(), 0);
  if (map == MAP_FAILED) return parse_log(read_stream_text(in), path, options);
  struct Unmap {
    void* p;
    std::size_t n;
    int slot;
    ~Unmap() {
      unregister_mapping(slot);
      ::munmap(p, n);
    }
  } unmap{map, size, register_mapping(map, size, path)};
  return parse_log(std::string_view(static_cast<const char*>(map), size), path, options);
}

}  // namespace

RateLog read_log(const std::string& path, const LogReadOptions& options) {
  options.validate();
  RateLog log = read_whole(path, options);
  TimeWindow window(options.start_s, options.end_s);
  window.keep(log);
  window.check_kept(path);
  if (options.notice) {
    ChannelCheck check;
    check.add(log);
    for (const std::string& w : check.warnings(path)) options.notice(w);
  }
  return log;
}

struct LogReader::State {
  std::unique_ptr<ImuStream> binary;  // a binary log's stream; null for CSV
  std::string path;
  LogReadOptions options;
  LogFormat format = LogFormat::csv;
  std::unique_ptr<InputFile> file;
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
  std::size_t block_bytes = 0;  // of text a block reads (0: 1 MiB a core)
  TimeWindow window{0, INFINITY};
  bool window_done = false;  // every later row is past --end-s
  // Rows can be passed over unread and a reader started at a mark: CSV read without a window.
  bool plain_csv() const { return !binary && window.all(); }
  ChannelCheck check;
  bool ended = false;
  void end() {  // once, at the end: what the check found
    if (std::exchange(ended, true) || !options.notice) return;
    for (const std::string& w : check.warnings(path)) options.notice(w);
  }

  bool fill(std::size_t want) {
    if (eof) return false;
    if (pos > 0) {
      buffer.erase(0, pos);
      pos = 0;
    }
    const std::size_t old = buffer.size();
    buffer.resize(old + want);
    std::size_t n = 0;
    while (n < want) {  // a pipe gives what it has: read on to the whole amount or the end
      const std::size_t got = file->read(buffer.data() + old + n, want - n);
      if (got == 0) break;
      n += got;
    }
    buffer.resize(old + n);
    bytes_read += n;
    if (n < want) eof = true;
    return n > 0;
  }
};

LogReader::LogReader(const std::string& path, const LogReadOptions& options) : state_(std::make_unique<State>()) {
  State& s = *state_;
  options.validate();
  s.path = path;
  s.options = options;
  s.window = TimeWindow(options.start_s, options.end_s);
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    s.format = LogFormat::rosbag2_folder;
    s.binary = open_imu_stream(path, s.format, options);
    return;
  }
  s.file = std::make_unique<InputFile>(path);
  s.format = detect_log_format(*s.file);
  if (s.format != LogFormat::csv) {
    s.binary = open_imu_stream(path, s.format, options);  // while s.file keeps a pipe's first bytes
    s.file.reset();
    return;
  }
  if (s.file->seekable()) s.file_size = static_cast<std::size_t>(s.file->size());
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
    if (s.buffer.size() > kMaxLineBytes) refuse_long_line(path, s.buffer, 0);
  }
  if (s.buffer.empty()) throw_at(path, 0, "empty file: expected a header row such as t,gx,gy,gz");
  s.layout = parse_header(s.buffer, path, s.names, body, header_line);
  s.pos = body;
  s.line = header_line + 1;
}

LogReader::~LogReader() = default;

const std::vector<std::string>& LogReader::names() const {
  return state_->binary ? state_->binary->names() : state_->names;
}
std::size_t LogReader::bytes_read() const { return state_->binary ? state_->binary->bytes_read() : state_->bytes_read; }
std::size_t LogReader::file_size() const { return state_->binary ? state_->binary->file_size() : state_->file_size; }
LogFormat LogReader::format() const { return state_->format; }
std::string LogReader::topic() const { return state_->binary ? state_->binary->topic() : std::string(); }
bool LogReader::ros_topic() const { return state_->binary && state_->binary->ros_topic(); }

bool LogReader::next(RateLog& block) {
  State& s = *state_;
  while (!s.window_done) {
    if (!next_block(block)) {
      s.window.check_kept(s.path);
      s.end();
      return false;
    }
    s.window_done = !s.window.keep(block);
    if (block.rows() > 0) {
      s.check.add(block);
      return true;
    }
  }
  s.window.check_kept(s.path);
  s.end();
  return false;
}

namespace {

// The newlines of [p, stop), which ends with one, or SIZE_MAX where a line of it is not a row as
// parse_lines reads one (it starts blank, with a space, a tab or '#'). Sixteen bytes a step.
std::size_t plain_row_count(const char* p, const char* stop) {
  auto odd_start = [](unsigned char c) { return c == ' ' || c == '\t' || c == '#' || c == '\r' || c == '\n'; };
  constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  const std::size_t n = static_cast<std::size_t>(stop - p);
  if (n == 0) return 0;
  if (odd_start(static_cast<unsigned char>(p[0]))) return kNone;
  std::size_t lines = 0, i = 0;
#if defined(__SSE2__)
  const __m128i nl = _mm_set1_epi8('\n'), sp = _mm_set1_epi8(' '), tab = _mm_set1_epi8('\t'), hash = _mm_set1_epi8('#'),
                cr = _mm_set1_epi8('\r');
  unsigned odd = 0;
  for (; i + 17 <= n; i += 16) {  // bytes i .. i + 15 and the ones after them
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i));
    const __m128i w = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i + 1));
    const __m128i starts = _mm_or_si128(
        _mm_or_si128(_mm_cmpeq_epi8(w, nl), _mm_cmpeq_epi8(w, sp)),
        _mm_or_si128(_mm_or_si128(_mm_cmpeq_epi8(w, tab), _mm_cmpeq_epi8(w, hash)), _mm_cmpeq_epi8(w, cr)));
    const auto at = static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpeq_epi8(v, nl)));
    odd |= at & static_cast<unsigned>(_mm_movemask_epi8(starts));
    lines += static_cast<std::size_t>(__builtin_popcount(at));
  }
  if (odd != 0) return kNone;
#endif
  for (; i < n; ++i) {
    if (p[i] != '\n') continue;
    ++lines;
    if (i + 1 < n && odd_start(static_cast<unsigned char>(p[i + 1]))) return kNone;
  }
  return lines;
}

}  // namespace

void LogReader::set_block_bytes(std::size_t bytes) { state_->block_bytes = bytes; }

bool LogReader::mark(Mark& m) const {
  const State& s = *state_;
  if (!s.plain_csv()) return false;
  m.offset = s.bytes_read - (s.buffer.size() - s.pos);  // the file is read from its start, in order
  m.line = s.line;
  m.rows = s.rows;
  m.last_t = s.last_t;
  return true;
}

bool LogReader::seek(const Mark& m) {
  State& s = *state_;
  if (!s.plain_csv()) return false;
  s.file->seek(m.offset);
  s.buffer.clear();
  s.pos = 0;
  s.eof = false;
  s.bytes_read = static_cast<std::size_t>(m.offset);
  s.line = m.line;
  s.rows = m.rows;
  s.last_t = m.last_t;
  return true;
}

bool LogReader::skip_rows(std::size_t n, std::size_t& skipped) {
  State& s = *state_;
  skipped = 0;
  if (!s.plain_csv()) return false;
  constexpr std::size_t kRead = std::size_t{1} << 20, kPiece = std::size_t{1} << 16;
  while (skipped < n) {
    const char* p = s.buffer.data() + s.pos;
    const char* end = s.buffer.data() + s.buffer.size();
    const char* last_nl =
        p < end ? static_cast<const char*>(::memrchr(p, '\n', static_cast<std::size_t>(end - p))) : nullptr;
    if (!last_nl && !s.eof) {  // no whole line in the buffer: read more
      if (static_cast<std::size_t>(end - p) > kMaxLineBytes) refuse_long_line(s.path, s.buffer, s.pos, s.line);
      s.fill(kRead);
      continue;
    }
    if (p == end) break;  // the end of the file
    // The buffer's whole lines (and, at the end of the file, its last one), in pieces of about
    // 64 KiB: a piece whose lines are all rows and all to be skipped goes at once (its rows are
    // its newlines), any other line by line.
    const char* stop = s.eof ? end : last_nl + 1;
    while (p < stop && skipped < n) {
      const char* cut = p + std::min<std::size_t>(kPiece, static_cast<std::size_t>(stop - p));
      if (cut < stop) {
        const char* nl = static_cast<const char*>(std::memchr(cut, '\n', static_cast<std::size_t>(stop - cut)));
        cut = nl ? nl + 1 : stop;
      }
      if (cut[-1] == '\n') {
        const std::size_t lines = plain_row_count(p, cut);
        if (lines <= n - skipped) {
          skipped += lines;
          s.line += lines;
          p = cut;
          continue;
        }
      }
      while (p < cut && skipped < n) {
        const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(cut - p)));
        const char* line_end = nl ? nl : cut;
        if (is_row_text(line_text(p, line_end), line_end)) ++skipped;  // a row as parse_lines reads one
        ++s.line;
        p = nl ? nl + 1 : cut;
      }
    }
    s.pos = static_cast<std::size_t>(p - s.buffer.data());
  }
  s.rows += skipped;
  return true;
}

bool LogReader::next_block(RateLog& block) {
  State& s = *state_;
  if (s.binary) return s.binary->next(block);
  block.source = s.path;
  block.names = s.names;
  block.columns.resize(s.layout.ncols);
  for (auto& c : block.columns) c.clear();
  block.line_marks.clear();
  // 1 MiB of text a core: the cores the options allow parse one block together.
  const unsigned threads = thread_count(s.options.threads);
  const std::size_t chunk = s.block_bytes > 0 ? s.block_bytes : (std::size_t{1} << 20) * std::min(threads, 8u);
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
        if (static_cast<std::size_t>(end - begin) > kMaxLineBytes) refuse_long_line(s.path, s.buffer, s.pos, s.line);
        if (s.fill(chunk)) continue;  // one very long line: read more
        stop = end;
      } else {
        stop = nl + 1;
      }
    }
    // A small block is not worth a second thread.
    const unsigned parts = static_cast<std::size_t>(stop - begin) < (std::size_t{256} << 10) ? 1 : threads;
    s.line += parse_body(begin, stop, s.layout, parts, s.path, s.line, s.last_t, block, nullptr);
    s.pos = static_cast<std::size_t>(stop - s.buffer.data());
    const std::size_t n = block.columns[0].size();
    if (n == 0 && s.pos == s.buffer.size() && s.eof) return false;
    if (n == 0) continue;  // only comments in this chunk
    s.rows += n;
    scale_counts(block.columns, s.layout, s.options.gyro_lsb_per_dps, s.options.accel_lsb_per_g);
    return true;
  }
}

}  // namespace gyrocal
