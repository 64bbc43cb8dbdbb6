// gyrocal guide's session (guide/guide.hpp) on any stream: the bytes read as gyrocal's stream
// lines (acquire/lines.hpp), as record reads them, and each sample fed to a Ferraris, a
// multi-position and a static session. Whatever the samples (times that go back or jump, rates
// at full scale, no accelerometer), the session neither crashes nor promises what it cannot: its
// progress stays within 0 to 1, and the annotation it would give the fit names rows of the log.
#include <cmath>
#include <cstdlib>
#include <string_view>

#include "gyrocal/acquire/lines.hpp"
#include "gyrocal/guide/guide.hpp"

#include "fuzz_support.hpp"

namespace {

void check(const gyrocal::GuideSession& s) {
  const double p = s.view().progress;
  if (!(p >= 0 && p <= 1)) std::abort();
  for (const auto& [name, rows] : s.parts())
    if (rows.first > rows.second || rows.second >= s.log().rows()) std::abort();
}

}  // namespace

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (int mode = 0; mode < 3; ++mode)
    fuzz::expect_accept_or_refuse([&] {
      GuideOptions o;
      ProcedureOptions po;
      po.kind = mode == 1 ? ProcedureKind::multi_position : ProcedureKind::ferraris;
      po.poses = 3;
      po.initial_rest_s = 2;
      o.procedure = make_procedure(po);
      o.mode = mode == 2 ? GuideMode::static_log : GuideMode::procedure;
      o.minutes = 0.05;
      o.detect_every_s = 0.05;
      GuideSession session(o);
      LineOptions lo;
      lo.format = StreamFormat::gyrocal;
      LineParser parser{lo};
      std::size_t from = 0, n = 0;
      double t0 = NAN;
      while (from <= text.size() && !session.finished() && session.refusal().empty()) {
        std::size_t nl = text.find('\n', from);
        if (nl == std::string_view::npos) nl = text.size();
        LiveSample s;
        if (parser.parse(text.substr(from, nl - from), s) == LineKind::sample) {
          if (std::isnan(t0)) t0 = s.t_s;
          session.add(std::isfinite(s.t_s) ? s.t_s - t0 : static_cast<double>(n) / 100, s);
          (void)session.take_messages();
          ++n;
        }
        from = nl + 1;
      }
      check(session);
    });
  return 0;
}
