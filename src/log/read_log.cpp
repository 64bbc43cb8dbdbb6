// Reading logs: the whole file mapped and parsed on all cores, or streamed in blocks through the
// format's stream, with the time window and the channel checks.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fcntl.h>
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

#include "csv_parse_internal.hpp"
#include "imu_stream.hpp"

namespace gyrocal {

using namespace internal;  // the parser shared with nothing outside log/

namespace internal {

// Here, apart from parse_lines (csv_parse.cpp): in one file with it, parse_log measured 3 to 6 %
// slower (BM_ParseLog, bench/compare_builds.sh).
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
    if (part.rows > 0 && layout.t >= 0) first_t[k] = part.dest[static_cast<std::size_t>(layout.t)][0];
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
    if (part.rows && layout.t >= 0) last_t = out.columns[static_cast<std::size_t>(layout.t)][rows + part.rows - 1];
    rows += part.rows;
    line += part.lines;
  }
  for (auto& c : out.columns) c.resize(rows);
  return line - first_line;
}

}  // namespace internal

RateLog parse_log(std::string_view text, const std::string& source, const LogReadOptions& options) {
  RateLog log;
  log.source = source;
  std::size_t body = 0, header_line = 0;
  const Layout layout = parse_header(text, source, options, log.names, body, header_line);
  const char* begin = text.data() + body;
  const char* end = text.data() + text.size();
  unsigned threads = thread_count(options.threads);
  if (static_cast<std::size_t>(end - begin) < (std::size_t(4) << 20)) threads = 1;
  double last_t = NAN;
  parse_body(begin, end, layout, threads, source, header_line + 1, last_t, log,
             options.progress ? &options.progress : nullptr);
  if (log.rows() == 0) throw_at(source, 0, "no data rows after the header");
  scale_columns(log, layout, options, 0);
  return log;
}

namespace {

// A binary log read whole: its stream's blocks, appended.
RateLog read_binary_log(const std::string& path, LogFormat format, const LogReadOptions& options) {
  const std::unique_ptr<ImuStream> stream = open_imu_stream(path, format, options);
  RateLog log;
  log.source = path;
  log.topic = stream->topic();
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
  std::unique_ptr<ImuStream> stream;
  std::string path;
  LogReadOptions options;
  LogFormat format = LogFormat::csv;
  TimeWindow window{0, INFINITY};
  bool window_done = false;  // every later row is past --end-s
  ChannelCheck check;
  bool ended = false;
  void end() {  // once, at the end: what the check found
    if (std::exchange(ended, true) || !options.notice) return;
    for (const std::string& w : check.warnings(path)) options.notice(w);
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
    s.stream = open_imu_stream(path, s.format, options);
    return;
  }
  auto file = std::make_unique<InputFile>(path);
  s.format = detect_log_format(*file);
  if (s.format == LogFormat::csv)
    s.stream = open_csv(std::move(file), options);
  else
    s.stream = open_imu_stream(path, s.format, options);  // while `file` keeps a pipe's first bytes
}

LogReader::~LogReader() = default;

const std::vector<std::string>& LogReader::names() const { return state_->stream->names(); }
std::size_t LogReader::bytes_read() const { return state_->stream->bytes_read(); }
std::size_t LogReader::file_size() const { return state_->stream->file_size(); }
LogFormat LogReader::format() const { return state_->format; }
std::string LogReader::topic() const { return state_->stream->topic(); }
bool LogReader::ros_topic() const { return state_->stream->ros_topic(); }

bool LogReader::next(RateLog& block) {
  State& s = *state_;
  while (!s.window_done) {
    if (!s.stream->next(block)) {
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

// Rows passed over, and marks, count the rows of the file: only without a time window.
void LogReader::set_block_bytes(std::size_t bytes) { state_->stream->set_block_bytes(bytes); }
bool LogReader::mark(Mark& m) const { return state_->window.all() && state_->stream->mark(m); }
bool LogReader::seek(const Mark& m) { return state_->window.all() && state_->stream->seek(m); }
bool LogReader::skip_rows(std::size_t n, std::size_t& skipped) {
  skipped = 0;
  return state_->window.all() && state_->stream->skip_rows(n, skipped);
}

}  // namespace gyrocal
