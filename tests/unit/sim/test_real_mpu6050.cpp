// The simulator against the real chip: the mpu6050-hand profile, set as the real unit was (DLPF
// mode 0, read at 100 Hz), must match the Allan deviation of that unit's static recording within
// 30 % from 0.1 s to 10 s, on every gyro and accelerometer axis. The figures are printed.
#include <cmath>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "gyrocal/noise/allan.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/sim/handheld.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// A hand-held "session" that is one rest: a static log with the accelerometer.
Procedure one_rest(double seconds) {
  Procedure p;
  p.kind = ProcedureKind::multi_position;
  ProcedureStep s;
  s.kind = StepKind::rest;
  s.name = "rest";
  s.up = Eigen::Vector3d(0.02, 0.03, 1).normalized();
  s.duration_s = seconds;
  p.steps.push_back(s);
  return p;
}

// The Allan deviation of the profile: the RMS over `seeds` simulated logs as long as the real one.
std::vector<AllanColumn> simulated_allan(const DeviceProfile& device,
                                         double seconds,
                                         int seeds,
                                         const std::filesystem::path& dir) {
  std::vector<AllanColumn> mean;
  for (int seed = 1; seed <= seeds; ++seed) {
    HandheldOptions o;
    o.seed = static_cast<std::uint64_t>(seed);
    const std::string path = (dir / fmt::format("sim{}.csv", seed)).string();
    write_log(path, simulate_handheld(one_rest(seconds), device, o));
    const AllanLog a = allan_of_log(path);
    if (mean.empty()) {
      mean = a.columns;
      for (AllanColumn& c : mean)
        for (AllanPoint& p : c.adev) p.dev = p.dev * p.dev;
    } else {
      for (std::size_t c = 0; c < mean.size(); ++c)
        for (std::size_t k = 0; k < mean[c].adev.size(); ++k)
          mean[c].adev[k].dev += std::pow(a.columns[c].adev[k].dev, 2);
    }
  }
  for (AllanColumn& c : mean)
    for (AllanPoint& p : c.adev) p.dev = std::sqrt(p.dev / seeds);
  return mean;
}

TEST(RealMpu6050, ProfileMatchesTheUnitsAllanDeviationWithinThirtyPercent) {
  const std::string real_path = test::source_dir() + "/tests/data/mpu6050-hand/static_tinit_449s.csv";
  const AllanLog real = allan_of_log(real_path);
  const double seconds = static_cast<double>(real.rows) / 100.0;
  const auto dir = test::temp_dir("real-mpu6050");
  const std::vector<AllanColumn> sim = simulated_allan(load_device("mpu6050-hand"), seconds, 4, dir);
  ASSERT_EQ(sim.size(), real.columns.size());
  std::string table = "tau_s";
  for (const AllanColumn& c : real.columns) table += fmt::format("  {:>22}", c.name + " real/sim");
  table += "\n";
  double worst = 0;
  for (std::size_t k = 0; k < real.columns[0].adev.size(); ++k) {
    const double tau = real.columns[0].adev[k].tau_s;
    if (tau < 0.1 || tau > 10.5) continue;
    table += fmt::format("{:5.2f}", tau);
    for (std::size_t c = 0; c < real.columns.size(); ++c) {
      ASSERT_EQ(sim[c].name, real.columns[c].name);
      const double r = real.columns[c].adev[k].dev, s = sim[c].adev[k].dev;
      table += fmt::format("  {:9.3e}/{:9.3e} {:+3.0f}%", r, s, 100 * (s / r - 1));
      worst = std::max(worst, std::abs(s / r - 1));
      EXPECT_LT(std::abs(s / r - 1), 0.30) << real.columns[c].name << " at " << tau << " s";
    }
    table += "\n";
  }
  fmt::print("{}worst difference {:.0f} %\n", table, 100 * worst);
}

TEST(RealMpu6050, FilterOffFoldsTheNoiseIntoTheBand) {
  // The datasheet profile at DLPF mode 3 (42 Hz) and mode 0 (256 Hz at 8 kHz), both read at
  // 100 Hz: the noise above 50 Hz folds in, and the noise density read off the curve grows by the
  // square root of the bandwidths' ratio folded over (about 2.2 here).
  const auto dir = test::temp_dir("dlpf-fold");
  const DeviceProfile mode3 = with_dlpf_mode(load_device("mpu6050"), 3);
  const DeviceProfile mode0 = with_dlpf_mode(load_device("mpu6050"), 0);
  const std::vector<AllanColumn> a3 = simulated_allan(mode3, 120, 1, dir);
  const std::vector<AllanColumn> a0 = simulated_allan(mode0, 120, 1, dir);
  for (int i = 0; i < 3; ++i) {
    // ADEV at tau = 1.28 s (m = 128) times sqrt(tau): white noise's N.
    const auto at_1s = [](const AllanColumn& c) {
      for (const AllanPoint& p : c.adev)
        if (p.m == 128) return p.dev * std::sqrt(p.tau_s);
      return 0.0;
    };
    const double n3 = at_1s(a3[static_cast<std::size_t>(i)]), n0 = at_1s(a0[static_cast<std::size_t>(i)]);
    fmt::print("{}: noise density {:.4f} deg/s/sqrt(Hz) at DLPF 3, {:.4f} at DLPF 0 (x{:.2f})\n",
               a0[static_cast<std::size_t>(i)].name, n3, n0, n0 / n3);
    EXPECT_GT(n0 / n3, 1.9);
    EXPECT_LT(n0 / n3, 2.6);
  }
}

}  // namespace
}  // namespace gyrocal
