// The serial line formats (acquire/lines.hpp): any bytes, cut into lines as record cuts them, in
// every format and told apart automatically, with and without the counts' scales. Every line is
// a sample, a header, a banner or corrupt, or the parser refuses with an Error; a sample's numbers
// are finite (a temperature may be absent, NaN) and its sequence number is a counter or -1.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "gyrocal/acquire/lines.hpp"
#include "gyrocal/core/error.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (int scales = 0; scales < 2; ++scales)
    for (const auto& entry : kStreamFormats.entries)
      fuzz::expect_accept_or_refuse([&] {
        LineOptions o;
        o.format = entry.value;
        if (scales == 1) {
          o.lsb_per_dps = 131;
          o.accel_lsb_per_g = 16384;
          o.temp_lsb_per_c = 340;
          o.columns = {"t", "gx", "gy", "gz", "temp"};
        }
        LineParser p{o};
        std::size_t from = 0;
        while (from <= text.size()) {
          std::size_t nl = text.find('\n', from);
          if (nl == std::string_view::npos) nl = text.size();
          LiveSample s;
          if (p.parse(text.substr(from, nl - from), s) == LineKind::sample) {
            // a crash for libFuzzer: these are the parser's promises, not a refusal
            for (int i = 0; i < 3; ++i)
              if (!std::isfinite(s.gyro_dps[i]) || !std::isfinite(s.accel_mps2[i])) std::abort();
            if (std::isinf(s.temp_c)) std::abort();
            if (s.seq < -1) std::abort();
          }
          from = nl + 1;
        }
      });
  return 0;
}
