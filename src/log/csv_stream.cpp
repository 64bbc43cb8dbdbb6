// A CSV log as a stream: its header read at the start, then blocks of about a MiB of text a core
// parsed on those cores; rows passed over unread, and marks to start another reader at.
#include <algorithm>
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/input_file.hpp"
#include "gyrocal/core/parallel.hpp"

#include "csv_parse_internal.hpp"
#include "imu_stream.hpp"

namespace gyrocal::internal {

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

class CsvStream final : public ImuStream {
 public:
  CsvStream(std::unique_ptr<InputFile> file, const LogReadOptions& options)
      : path_(file->path()), options_(options), file_(std::move(file)) {
    if (file_->seekable()) file_size_ = static_cast<std::size_t>(file_->size());
    // Read until the header row is complete.
    std::size_t body = 0, header_line = 0;
    while (true) {
      fill(1 << 16);
      const std::string_view text(buffer_);
      bool complete = eof_;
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
      if (buffer_.size() > kMaxLineBytes) refuse_long_line(path_, buffer_, 0);
    }
    if (buffer_.empty()) throw_at(path_, 0, "empty file: expected a header row such as t,gx,gy,gz");
    layout_ = parse_header(buffer_, path_, options_, names_, body, header_line);
    pos_ = body;
    line_ = header_line + 1;
  }

  const std::vector<std::string>& names() const override { return names_; }
  std::size_t bytes_read() const override { return bytes_read_; }
  std::size_t file_size() const override { return file_size_; }
  bool append_rows() override { return false; }  // a block is a MiB of text a core, parsed in place
  void set_block_bytes(std::size_t bytes) override { block_bytes_ = bytes; }

  bool next(RateLog& block) override {
    block.source = path_;
    block.names = names_;
    block.columns.resize(layout_.ncols);
    for (auto& c : block.columns) c.clear();
    block.line_marks.clear();
    // 1 MiB of text a core: the cores the options allow parse one block together.
    const unsigned threads = thread_count(options_.threads);
    const std::size_t chunk = block_bytes_ > 0 ? block_bytes_ : (std::size_t{1} << 20) * std::min(threads, 8u);
    while (true) {
      const std::size_t available = buffer_.size() - pos_;
      if (available < chunk && !eof_) fill(chunk);
      const char* begin = buffer_.data() + pos_;
      const char* end = buffer_.data() + buffer_.size();
      if (begin == end) return false;
      const char* stop = end;
      if (!eof_) {
        const char* nl = static_cast<const char*>(::memrchr(begin, '\n', static_cast<std::size_t>(end - begin)));
        if (!nl) {
          if (static_cast<std::size_t>(end - begin) > kMaxLineBytes) refuse_long_line(path_, buffer_, pos_, line_);
          if (fill(chunk)) continue;  // one very long line: read more
          stop = end;
        } else {
          stop = nl + 1;
        }
      }
      // A small block is not worth a second thread.
      const unsigned parts = static_cast<std::size_t>(stop - begin) < (std::size_t{256} << 10) ? 1 : threads;
      line_ += parse_body(begin, stop, layout_, parts, path_, line_, last_t_, block, nullptr);
      pos_ = static_cast<std::size_t>(stop - buffer_.data());
      const std::size_t n = block.columns[0].size();
      if (n == 0 && pos_ == buffer_.size() && eof_) return false;
      if (n == 0) continue;  // only comments in this chunk
      scale_columns(block, layout_, options_, rows_);
      rows_ += n;
      return true;
    }
  }

  bool mark(LogReader::Mark& m) const override {
    m.offset = bytes_read_ - (buffer_.size() - pos_);  // the file is read from its start, in order
    m.line = line_;
    m.rows = rows_;
    m.last_t = last_t_;
    return true;
  }

  bool seek(const LogReader::Mark& m) override {
    file_->seek(m.offset);
    buffer_.clear();
    pos_ = 0;
    eof_ = false;
    bytes_read_ = static_cast<std::size_t>(m.offset);
    line_ = m.line;
    rows_ = m.rows;
    last_t_ = m.last_t;
    return true;
  }

  bool skip_rows(std::size_t n, std::size_t& skipped) override {
    skipped = 0;
    constexpr std::size_t kRead = std::size_t{1} << 20, kPiece = std::size_t{1} << 16;
    while (skipped < n) {
      const char* p = buffer_.data() + pos_;
      const char* end = buffer_.data() + buffer_.size();
      const char* last_nl =
          p < end ? static_cast<const char*>(::memrchr(p, '\n', static_cast<std::size_t>(end - p))) : nullptr;
      if (!last_nl && !eof_) {  // no whole line in the buffer: read more
        if (static_cast<std::size_t>(end - p) > kMaxLineBytes) refuse_long_line(path_, buffer_, pos_, line_);
        fill(kRead);
        continue;
      }
      if (p == end) break;  // the end of the file
      // The buffer's whole lines (and, at the end of the file, its last one), in pieces of about
      // 64 KiB: a piece whose lines are all rows and all to be skipped goes at once (its rows are
      // its newlines), any other line by line.
      const char* stop = eof_ ? end : last_nl + 1;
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
            line_ += lines;
            p = cut;
            continue;
          }
        }
        while (p < cut && skipped < n) {
          const char* nl = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(cut - p)));
          const char* line_end = nl ? nl : cut;
          if (is_row_text(line_text(p, line_end), line_end)) ++skipped;  // a row as parse_lines reads one
          ++line_;
          p = nl ? nl + 1 : cut;
        }
      }
      pos_ = static_cast<std::size_t>(p - buffer_.data());
    }
    rows_ += skipped;
    return true;
  }

 private:
  std::string path_;
  LogReadOptions options_;
  std::unique_ptr<InputFile> file_;
  std::string buffer_;
  std::size_t pos_ = 0;  // first unparsed byte of buffer_
  bool eof_ = false;
  std::size_t line_ = 0;  // line number of buffer_[pos_]
  std::vector<std::string> names_;
  Layout layout_;
  double last_t_ = NAN;
  std::size_t bytes_read_ = 0;
  std::size_t file_size_ = 0;
  std::size_t rows_ = 0;
  std::size_t block_bytes_ = 0;  // of text a block reads (0: 1 MiB a core)

  bool fill(std::size_t want) {
    if (eof_) return false;
    if (pos_ > 0) {
      buffer_.erase(0, pos_);
      pos_ = 0;
    }
    const std::size_t old = buffer_.size();
    buffer_.resize(old + want);
    std::size_t n = 0;
    while (n < want) {  // a pipe gives what it has: read on to the whole amount or the end
      const std::size_t got = file_->read(buffer_.data() + old + n, want - n);
      if (got == 0) break;
      n += got;
    }
    buffer_.resize(old + n);
    bytes_read_ += n;
    if (n < want) eof_ = true;
    return n > 0;
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_csv(std::unique_ptr<InputFile> file, const LogReadOptions& options) {
  return std::make_unique<CsvStream>(std::move(file), options);
}

}  // namespace gyrocal::internal
