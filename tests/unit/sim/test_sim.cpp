#include <cmath>
#include <map>

#include "gyrocal/paper/reproduce.hpp"
#include "gyrocal/segment/plateau.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/handheld.hpp"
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

// The simulators' settings are checked before anything is simulated.
TEST(Sim, SettingsOutOfRangeAreUsageErrors) {
  SimOptions o;
  o.block_rows = 0;
  test::expect_error([&] { o.validate(); }, {"1 row or more"}, ErrorKind::usage);
  const auto bad = [](auto change, const char* text) {
    HandheldOptions h;
    change(h);
    test::expect_error([&] { h.validate(); }, {text}, ErrorKind::usage);
  };
  bad([](HandheldOptions& h) { h.pose_error_deg = NAN; }, "--pose-error-deg");
  bad([](HandheldOptions& h) { h.wobble_deg = 31; }, "--wobble-deg");
  bad([](HandheldOptions& h) { h.rate_variation = 0.9; }, "--rate-variation");
  bad([](HandheldOptions& h) { h.gravity_mps2 = 1.62; }, "gravity must be Earth's");
  EXPECT_NO_THROW(HandheldOptions{}.validate());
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
  const double fc = d.gyro.lowpass_hz, q = 1.0 / d.gyro.lsb_per_dps, N = d.gyro.noise_density_dps_rthz[0];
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
  d.gyro.noise_density_dps_rthz.setConstant(0);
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
  const PaperTables t = paper_tables();
  int compared = 0;
  for (std::size_t k = 0; k < t.rate_dps.size(); ++k) {
    const double rate = t.rate_dps[k], published = t.mean_dps[k][0];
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

TEST(Sim, StreamingToASinkGivesTheLogInMemory) {
  const DeviceProfile d = load_device("mpu6050");
  RateListPlanOptions o;
  o.rates_dps = {-3, 40};
  o.frames = {Frame::outer, Frame::inner};
  o.timing.hold_s = 4;
  const RatePlan plan = make_rate_list_plan(o);
  const RateLog whole = simulate(plan, d, SimOptions(11));
  SimOptions streamed(11);
  streamed.block_rows = 777;  // not a divisor of the row count: the last block is shorter
  std::vector<std::vector<double>> columns(whole.names.size());
  std::size_t blocks = 0;
  streamed.sink = [&](const RateLog& block) {
    ++blocks;
    ASSERT_EQ(block.names, whole.names);
    for (std::size_t c = 0; c < columns.size(); ++c)
      columns[c].insert(columns[c].end(), block.columns[c].begin(), block.columns[c].end());
  };
  EXPECT_EQ(simulate(plan, d, streamed).rows(), 0u);
  ASSERT_GT(whole.rows() % 777, 0u);
  EXPECT_EQ(blocks, whole.rows() / 777 + 1);
  EXPECT_EQ(columns, whole.columns);
}

TEST(Sim, TheTableFollowsThePlanTimeline) {
  const DeviceProfile d = test::clean_device();
  const RatePlan plan = one_step(Frame::middle, -20, 3);
  const std::vector<PlanPhase> phases = plan_timeline(plan);
  ASSERT_EQ(phases.size(), 4u);
  EXPECT_EQ(phases[0].kind, PhaseKind::ramp_up);
  EXPECT_EQ(phases[3].kind, PhaseKind::rest);
  EXPECT_DOUBLE_EQ(phases[1].start_s, 20.0 / plan.accel_dps2);
  EXPECT_DOUBLE_EQ(phases[3].end_s, plan.duration_s());
  const RateLog log = simulate(plan, d);
  const std::vector<double>& t = log.t_s();
  const std::vector<double>& wy = log.true_dps(1);
  // At the hold's rate during the hold, at rest during the rest, between the two on the ramps
  // (away from the edges by more than an output sample, which averages the samples inside it).
  std::size_t checked = 0;
  for (std::size_t r = 0; r < log.rows(); ++r)
    for (const PlanPhase& ph : phases) {
      if (t[r] < ph.start_s + 0.05 || t[r] > ph.end_s - 0.05) continue;
      ++checked;
      if (ph.slope_dps2 == 0) {
        EXPECT_NEAR(wy[r], ph.start_dps, 1e-9) << t[r];
      } else {
        EXPECT_LE(std::abs(wy[r]), 20.0 + 1e-9) << t[r];
        EXPECT_LT(wy[r], 0.0) << t[r];
      }
    }
  EXPECT_GT(checked, log.rows() / 2);
}

}  // namespace
}  // namespace gyrocal
