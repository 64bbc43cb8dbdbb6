// The simulation of a hand-held session, gyro and accelerometer.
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

TEST(Handheld, SimulationIsReproducibleAndHasGravity) {
  const DeviceProfile d = load_device("mpu6050");
  const Procedure p = make_procedure(ProcedureOptions{});
  HandheldOptions o;
  const RateLog a = simulate_handheld(p, d, o), b = simulate_handheld(p, d, o);
  ASSERT_EQ(a.columns, b.columns);
  o.seed = 2;
  const RateLog c = simulate_handheld(p, d, o);
  EXPECT_NE(a.column("gx"), c.column("gx"));
  // At rest the accelerometer reads about g.
  const double n = Eigen::Vector3d(a.column("ax")[0], a.column("ay")[0], a.column("az")[0]).norm();
  EXPECT_NEAR(n, kStandardGravity, 0.8);
  test::expect_error([&] { simulate_handheld(p, load_device("paper"), o); }, {"accelerometer"}, ErrorKind::usage);
}

}  // namespace
}  // namespace gyrocal
