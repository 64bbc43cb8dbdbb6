// A hand-held session's log as CSV, through the static detector, both fits and the turn test:
// any input is calibrated or refused with a message, never crashes, hangs or reads out of bounds.
#include "gyrocal/evaluate/turns.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/report/tables.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  RateLog log;
  try {
    log = parse_log(fuzz::text_of(data, size), "fuzz-session.csv");
  } catch (const Error&) {
    return 0;
  }
  for (ProcedureKind kind : {ProcedureKind::ferraris, ProcedureKind::multi_position})
    fuzz::expect_accept_or_refuse([&] {
      HandheldFitOptions o;
      o.procedure = kind;
      const HandheldFit fit = fit_handheld(log, o);
      (void)handheld_report(fit);
      (void)check_turns(log, fit.model);
    });
  fuzz::expect_accept_or_refuse([&] {
    const LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
    (void)turns_table(check_turns(log, identity), 90);
  });
  return 0;
}
