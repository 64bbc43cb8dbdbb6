// The static detector on a simulated hand-held session.
#include <Eigen/Geometry>
#include <cmath>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <set>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lm.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/rotation.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/segment/static_detect.hpp"
#include "gyrocal/sim/handheld.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Handheld, DetectorFindsEveryRest) {
  const DeviceProfile d = load_device("mpu6050");
  for (ProcedureKind kind : {ProcedureKind::ferraris, ProcedureKind::multi_position}) {
    ProcedureOptions po;
    po.kind = kind;
    const Procedure p = make_procedure(po);
    const RateLog log = simulate_handheld(p, d, HandheldOptions{});
    const StaticDetection det = detect_static(log);
    ASSERT_EQ(det.intervals.size(), p.poses()) << to_string(kind);
    // Every interval lies inside a planned rest.
    double t = 0;
    std::size_t k = 0;
    for (const ProcedureStep& s : p.steps) {
      if (s.kind == StepKind::rest) {
        EXPECT_GE(det.intervals[k].start_s, t - 1e-9);
        EXPECT_LE(det.intervals[k].end_s, t + s.duration_s + 1e-9);
        EXPECT_GT(det.intervals[k].end_s - det.intervals[k].start_s, 0.6 * s.duration_s);
        ++k;
      }
      t += s.duration_s;
    }
  }
}

// The MPU-6050 at its noise (white noise density, quantisation, the Earth's rate) with the parts
// that give a hand-held session no single truth turned off: the temperature rise, the bias
// instability (the bias wanders by some 0.003 deg/s) and the 0.2 % full-scale nonlinearity (the
// K of fast hand motions is then a secant, 0.14 % off). docs/calibrating-without-a-rate-table.md
// gives the figures with them on.

}  // namespace
}  // namespace gyrocal
