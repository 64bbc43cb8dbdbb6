// The Levenberg-Marquardt solver beneath the hand-held fits, and attitude from rates.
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

TEST(LevenbergMarquardt, SettingsOutOfRangeAreRefused) {
  const Residuals r = [](const Eigen::VectorXd& p) { return Eigen::VectorXd(p.array() - 1.0); };
  const auto bad = [&](auto change, const char* text) {
    LmOptions o;
    change(o);
    test::expect_error([&] { levenberg_marquardt(r, Eigen::VectorXd::Zero(2), o); }, {text});
  };
  bad([](LmOptions& o) { o.max_iterations = 0; }, "max_iterations");
  bad([](LmOptions& o) { o.relative_tolerance = NAN; }, "tolerances");
  bad([](LmOptions& o) { o.initial_lambda = 0; }, "initial_lambda");
  bad([](LmOptions& o) { o.difference_step = 2; }, "difference_step");
  EXPECT_NEAR(levenberg_marquardt(r, Eigen::VectorXd::Zero(2)).p[0], 1.0, 1e-9);
}

TEST(LevenbergMarquardt, FitsAnExponentialAndGivesItsStandardErrors) {
  // y = 3 exp(-0.7 x) + noise of 0.01: the parameters within a few standard errors.
  Rng rng(5, Stream::user);
  std::vector<double> x, y;
  for (int k = 0; k < 50; ++k) {
    x.push_back(0.1 * k);
    y.push_back(3 * std::exp(-0.7 * x.back()) + 0.01 * rng.normal());
  }
  const Residuals r = [&](const Eigen::VectorXd& p) {
    Eigen::VectorXd out(50);
    for (int k = 0; k < 50; ++k)
      out[k] = p[0] * std::exp(-p[1] * x[static_cast<std::size_t>(k)]) - y[static_cast<std::size_t>(k)];
    return out;
  };
  const LmResult res = levenberg_marquardt(r, Eigen::Vector2d(1, 0.1));
  EXPECT_TRUE(res.converged()) << to_string(res.stop);
  EXPECT_NEAR(res.p[0], 3, 5 * res.standard_error[0]);
  EXPECT_NEAR(res.p[1], 0.7, 5 * res.standard_error[1]);
  EXPECT_GT(res.standard_error[0], 1e-4);
  EXPECT_LT(res.standard_error[0], 0.02);
  EXPECT_LT(res.cost, res.initial_cost / 100);
  // Stopped by its iteration limit: not converged, and it says why.
  LmOptions short_run;
  short_run.max_iterations = 2;
  const LmResult cut = levenberg_marquardt(r, Eigen::Vector2d(1, 0.1), short_run);
  EXPECT_FALSE(cut.converged());
  EXPECT_EQ(cut.stop, LmStop::iteration_limit);
  EXPECT_EQ(to_string(cut.stop), "the iteration limit");
}

TEST(Rotation, IntegratesAConstantRateExactly) {
  std::vector<double> t;
  for (int k = 0; k <= 100; ++k) t.push_back(0.01 * k);
  const Eigen::Vector3d w(30, -20, 60);  // deg/s for 1 s
  const Eigen::Quaterniond q = integrate_rates([&](std::size_t) { return w; }, t, 0, 100);
  EXPECT_NEAR(rotation_angle_deg(q), w.norm(), 1e-9);
  const Eigen::AngleAxisd aa(q);
  EXPECT_NEAR((aa.axis() - w.normalized()).norm(), 0, 1e-9);
}

}  // namespace
}  // namespace gyrocal
