// A serial capture read by --columns and --rate-hz (a CSV without a header or a time column): the
// whole-file parser and the streaming reader must agree on what they accept and on every value,
// the times made from the rate included. The first byte picks the capture's layout.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

#include "gyrocal/log/log.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  if (size < 1) return 0;
  LogReadOptions o;
  switch (data[0] % 4) {
    case 0:
      o.columns = {"temp", "ax", "ay", "az", "gx", "gy", "gz"}, o.rate_hz = 100;
      break;
    case 1:
      o.columns = {"gx", "gy", "gz", "temp"}, o.rate_hz = 1000, o.temp_lsb_per_c = 340, o.temp_offset_c = 36.53;
      break;
    case 2:
      o.columns = {"t", "gx", "gy", "gz", "extra"}, o.gyro_lsb_per_dps = 131;
      break;
    default:
      o.rate_hz = 50, o.gyro_dps_per_unit = 57.29577951308232;
      break;  // a header without t
  }
  o.threads = 1 + data[0] % 3;
  const std::string_view text = fuzz::text_of(data + 1, size - 1);
  bool whole_ok = false;
  RateLog whole;
  fuzz::expect_accept_or_refuse([&] {
    whole = parse_log(text, "capture.csv", o);
    whole_ok = true;
  });
  const std::string& path = fuzz::input_file("capture", text);
  if (detect_log_format(path) != LogFormat::csv) {
    std::remove(path.c_str());
    return 0;
  }
  bool stream_ok = false;
  std::size_t rows = 0;
  fuzz::expect_accept_or_refuse([&] {
    LogReader reader(path, o);
    reader.set_block_bytes(64);
    RateLog block;
    while (reader.next(block)) {
      if (whole_ok) {
        if (block.names != whole.names) std::abort();
        for (std::size_t c = 0; c < block.columns.size(); ++c)
          for (std::size_t r = 0; r < block.rows(); ++r)
            if (rows + r < whole.rows() && block.columns[c][r] != whole.columns[c][rows + r]) std::abort();
      }
      rows += block.rows();
    }
    if (rows == 0) throw Error("no rows");
    stream_ok = true;
  });
  std::remove(path.c_str());
  if (whole_ok && stream_ok && rows != whole.rows()) std::abort();
  return 0;
}
