#include <cmath>
#include <fstream>
#include <map>

#include "gyrocal/segment/plateau.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

RatePlan one_step(Frame frame, double rate_dps, double hold_s) {
  RateListPlanOptions o;
  o.rates_dps = {rate_dps};
  o.frames = {frame};
  o.timing.hold_s = hold_s;
  return make_rate_list_plan(o);
}

TEST(Sim, SameSeedSameLogOtherSeedOtherLog) {
  const DeviceProfile d = load_device("mpu6050");
  const RatePlan plan = one_step(Frame::middle, 20, 5);
  SimOptions a, b;
  a.seed = b.seed = 42;
  EXPECT_EQ(simulate(plan, d, a).columns, simulate(plan, d, b).columns);
  b.seed = 43;
  EXPECT_NE(simulate(plan, d, a).columns, simulate(plan, d, b).columns);
}

TEST(Sim, OutputIsQuantisedToTheChipsStep) {
  const DeviceProfile d = load_device("mpu6050");
  const RateLog log = simulate(one_step(Frame::outer, 7, 3), d);
  for (int i = 0; i < 3; ++i)
    for (double v : log.raw_dps(i)) {
      const double counts = v * 131.0;
      EXPECT_NEAR(counts, std::round(counts), 131.0 * 5e-7 + 1e-9);  // written to 1e-6 deg/s
    }
}

TEST(Sim, WhiteNoiseHasTheDensityThroughTheFilter) {
  DeviceProfile d = test::clean_device();
  const RateLog log = simulate(one_step(Frame::outer, 0, 600), d);
  // Two-sided density N^2 (one-sided 2 N^2) through a 2nd-order Butterworth of cut-off fc, whose
  // noise bandwidth is fc pi/(4 sin(pi/4)): variance 2 N^2 fc pi/(4 sin(pi/4)), plus the
  // quantisation step's q^2/12.
  const double fc = d.gyro.lowpass_hz, q = 1.0 / d.gyro.lsb_per_dps, N = d.gyro.noise_density_dps_rthz;
  const double expected_sd = std::sqrt(2 * N * N * fc * M_PI / (4 * std::sin(M_PI / 4)) + q * q / 12);
  for (int i = 0; i < 3; ++i) {
    RunningStats s;
    for (double v : log.raw_dps(i)) s.add(v);
    // Relative error of a standard deviation from n nearly independent samples: 1/sqrt(2n); allow 5 of them.
    const double tolerance = 5.0 / std::sqrt(2.0 * static_cast<double>(s.n)) * expected_sd;
    EXPECT_NEAR(s.sd(), expected_sd, tolerance) << "axis " << i;
    // The mean of white noise of density N over n samples at fs, T = n / fs: N / sqrt(T) (1 sigma).
    const double mean_sd = N * std::sqrt(d.gyro.sample_rate_hz) / std::sqrt(static_cast<double>(s.n));
    EXPECT_NEAR(s.mean, d.gyro.bias_dps[i], 5 * mean_sd) << "axis " << i;
  }
}

TEST(Sim, TableRampsAtThePlannedAcceleration) {
  DeviceProfile d = test::clean_device();
  RateListPlanOptions o;
  o.rates_dps = {50};
  o.timing.hold_s = 2;
  o.timing.accel_dps2 = 100;
  const RateLog log = simulate(make_rate_list_plan(o), d);
  const auto& w = log.true_dps(0);
  EXPECT_EQ(w[0], 0.0);
  EXPECT_NEAR(w[10], 10.0, 1e-9);  // 0.1 s at 100 deg/s^2
  EXPECT_NEAR(w[49], 49.0, 1e-9);
  EXPECT_EQ(w[60], 50.0);  // holding
  for (double v : log.true_dps(1)) EXPECT_EQ(v, 0.0);
  // Ramp up 0.5 s, hold 2 s, ramp down 0.5 s, rest 5 s.
  EXPECT_EQ(log.rows(), 800u);
  test::expect_error(
      [&] {
        RateListPlanOptions fast = o;
        fast.timing.accel_dps2 = 1e5;
        simulate(make_rate_list_plan(fast), d);
      },
      {"deg/s^2"});
}

TEST(Sim, OutputSaturatesAtFullScale) {
  DeviceProfile d = test::clean_device();
  const RateLog log = simulate(one_step(Frame::outer, 300, 2), d);
  double largest = 0;
  for (double v : log.raw_dps(0)) largest = std::max(largest, v);
  EXPECT_EQ(largest, 250.0);
}

TEST(Sim, ThresholdMakesTheGyroBlindAtLowRate) {
  DeviceProfile d = test::clean_device();
  for (auto& a : d.gyro.axis) a.threshold_dps = 1.2;
  SegmentOptions so;
  for (double rate : {1.0, -1.0, 3.0}) {
    const RateLog log = simulate(one_step(Frame::inner, rate, 30), d);
    const SegmentResult r = segment(log, nullptr, so);
    ASSERT_EQ(r.table.rows.size(), 1u);
    const double expected = rate > 2 ? d.gyro.bias_dps[2] + d.linear_K()(2, 2) * rate : d.gyro.bias_dps[2];
    EXPECT_NEAR(r.table.rows[0].raw_dps[2], expected, 0.01) << rate;
  }
}

TEST(Sim, EarthRateIsSeenThroughK) {
  DeviceProfile d = test::clean_device();
  d.table.earth_rate_dph = 15.041;
  d.table.latitude_deg = 60;
  d.gyro.noise_density_dps_rthz = 0;
  d.gyro.lsb_per_dps = 0;
  const RateLog log = simulate(one_step(Frame::outer, 0, 10), d);
  const double lat = 60 * M_PI / 180, w = 15.041 / 3600;
  const Eigen::Vector3d expected =
      d.gyro.bias_dps + d.linear_K() * Eigen::Vector3d(w * std::sin(lat), 0, w * std::cos(lat));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(log.raw_dps(i)[500], expected[i], 2e-6);
}

TEST(Sim, PaperProfileReproducesTable1AboveTheBlindZone) {
  // Outer frame only, as the paper published it.
  SeriesPlanOptions o;
  o.frames = {Frame::outer};
  o.timing.hold_s = 120;
  const RatePlan plan = make_series_plan(o);
  const RateLog log = simulate(plan, load_device("paper"));
  const SegmentResult r = segment(log, &plan);
  std::map<double, double> simulated;
  for (const Plateau& p : r.table.rows) simulated[p.rate_dps] = p.raw_dps[0];
  std::ifstream in(test::source_dir() + "/data/paper/table1_outer_frame_means.csv");
  std::string line;
  int compared = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'r') continue;
    const double rate = std::stod(line.substr(0, line.find(',')));
    const double published = std::stod(line.substr(line.find(',') + 1));
    ASSERT_EQ(simulated.count(rate), 1u) << rate;
    if (std::abs(rate) >= 2.5) {
      EXPECT_NEAR(simulated[rate], published, 0.02 * std::abs(published)) << rate;
      ++compared;
    } else if (std::abs(rate) <= 1.0) {
      EXPECT_LT(std::abs(simulated[rate]), 0.1) << "blind at " << rate;  // bias only
    }
  }
  EXPECT_EQ(compared, 18);
}

}  // namespace
}  // namespace gyrocal
