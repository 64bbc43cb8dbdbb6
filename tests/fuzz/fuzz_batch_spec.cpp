// The production line's spec reader (gyrocal.batch/1) and the serial number's comment-line
// reader: a spec it accepts has limits it can judge, each bound ordered.
#include <cmath>

#include "gyrocal/batch/spec.hpp"
#include "gyrocal/batch/unit.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  const std::string text(fuzz::text_of(data, size));
  fuzz::expect_accept_or_refuse([&] {
    const BatchSpec spec = parse_batch_spec(text, "fuzz-line.json", "/nonexistent", false);
    for (const LimitSpec& l : spec.limits) {
      if (!(l.min <= l.max) || find_figure(l.figure) == nullptr) std::abort();
      const LimitVerdict v =
          judge(l, 0.5 * (std::isfinite(l.min) ? l.min : 0) + 0.5 * (std::isfinite(l.max) ? l.max : 0), std::nullopt);
      if (std::isfinite(l.min) && std::isfinite(l.max) && !v.pass) std::abort();
    }
  });
  fuzz::expect_accept_or_refuse([&] {
    SerialSource s;
    s.kind = SerialSource::Kind::header;
    s.pattern = "serial";
    const std::string serial = serial_from_header(s, text);
    if (serial.empty()) std::abort();
  });
  return 0;
}
