// The log CSV reader: the whole-file parser (parallel, in memory) and the streaming reader (in
// blocks from a file), which must agree on what they accept and on every value; and rows skipped
// unread and a reader started at another's mark, after which the streaming reader must give the
// row and line that reading gives.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

#include "gyrocal/log/log.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  const std::string_view text = fuzz::text_of(data, size);
  bool whole_ok = false;
  RateLog whole;
  fuzz::expect_accept_or_refuse([&] {
    whole = parse_log(text, "fuzz.csv");
    whole_ok = true;
  });
  // The same bytes through the streaming reader.
  const std::string& path = fuzz::input_file("log", text);
  // Bytes that begin as a binary log's do are read by that format's reader (its own target), not
  // as CSV: only a CSV file is held to agree with parse_log.
  if (detect_log_format(path) != LogFormat::csv) {
    std::remove(path.c_str());
    return 0;
  }
  bool stream_ok = false;
  std::size_t rows = 0;
  bool same_values = true;
  fuzz::expect_accept_or_refuse([&] {
    LogReader reader(path);
    RateLog block;
    while (reader.next(block)) {
      if (whole_ok)
        for (std::size_t c = 0; c < block.columns.size() && c < whole.columns.size(); ++c)
          for (std::size_t r = 0; r < block.rows(); ++r)
            if (rows + r < whole.rows() && block.columns[c][r] != whole.columns[c][rows + r]) same_values = false;
      rows += block.rows();
    }
    if (rows == 0) throw Error("no rows");  // the whole-file parser refuses an empty body too
    stream_ok = true;
  });
  if (whole_ok && stream_ok && whole.rows() > 0) {
    // Skip to a row chosen by the input's size; the next row read must be that row, and a log
    // read whole is not refused after a skip.
    const std::size_t first = size % whole.rows();
    try {
      LogReader reader(path);
      std::size_t skipped = 0;
      if (!reader.skip_rows(first, skipped) || skipped != first) std::abort();
      RateLog block;
      if (!reader.next(block) || block.rows() == 0) std::abort();
      for (std::size_t c = 0; c < block.columns.size() && c < whole.columns.size(); ++c)
        if (block.columns[c][0] != whole.columns[c][first]) std::abort();
      if (block.line_of(0) != whole.line_of(first)) std::abort();
      // A second reader started at the first's mark, in blocks of a few bytes, reads on from there.
      LogReader::Mark m;
      const std::size_t at = first + block.rows();
      if (!reader.mark(m)) std::abort();
      if (at < whole.rows()) {
        LogReader second(path);
        second.set_block_bytes(64);
        if (!second.seek(m) || !second.next(block) || block.rows() == 0) std::abort();
        for (std::size_t c = 0; c < block.columns.size() && c < whole.columns.size(); ++c)
          if (block.columns[c][0] != whole.columns[c][at]) std::abort();
        if (block.line_of(0) != whole.line_of(at)) std::abort();
      }
    } catch (...) {
      std::abort();
    }
  }
  std::remove(path.c_str());
  if (whole_ok != stream_ok) std::abort();
  if (whole_ok && (rows != whole.rows() || !same_values)) std::abort();
  return 0;
}
