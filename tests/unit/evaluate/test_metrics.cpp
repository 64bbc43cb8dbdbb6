#include <Eigen/Dense>
#include <cmath>

#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/metrics.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

constexpr double kFullScale = 250.0;
constexpr double kCubic = 0.01, kAsym = 0.004, kThreshold = 0.3, kNoise = 0.005;

// The simulated axis response of device.hpp without noise: v(u) for one axis.
double response(double u) {
  if (std::abs(u) <= kThreshold) return 0.0;
  return u * (1 + kCubic * (u / kFullScale) * (u / kFullScale)) * (u > 0 ? 1 + kAsym / 2 : 1 - kAsym / 2);
}

// Least squares of v over the plateaus that metrics fits (zero rate, and sensed rotation):
// [bias, slope] or, with two slopes, [bias, slope+, slope-].
Eigen::VectorXd expected_fit(const std::vector<double>& rates, bool two_slopes) {
  std::vector<double> x;
  for (double r : rates)
    if (r == 0 || std::abs(r) > kThreshold) x.push_back(r);
  Eigen::MatrixXd A(static_cast<long>(x.size()), two_slopes ? 3 : 2);
  Eigen::VectorXd y(static_cast<long>(x.size()));
  for (std::size_t k = 0; k < x.size(); ++k) {
    const long r = static_cast<long>(k);
    A(r, 0) = 1;
    if (two_slopes)
      A(r, 1) = std::max(x[k], 0.0), A(r, 2) = std::min(x[k], 0.0);
    else
      A(r, 1) = x[k];
    y[r] = response(x[k]);
  }
  return A.colPivHouseholderQr().solve(y);
}

struct FigureRun {
  DeviceProfile device;
  RatePlan plan;
  RateLog log;
  PlateauTable means;
};

const FigureRun& figures_run() {
  static const FigureRun run = [] {
    FigureRun r;
    r.device = test::clean_device();
    r.device.gyro.noise_density_dps_rthz.setConstant(kNoise);
    for (auto& a : r.device.gyro.axis) {
      a.threshold_dps = kThreshold;
      a.nonlinearity_cubic = kCubic;
      a.asymmetry = kAsym;
    }
    SeriesPlanOptions po;
    po.series = Series::R10;
    po.max_dps = 200;
    po.timing.hold_s = 20;
    po.timing.rest_s = 2;
    po.zero_hold_s = 2000;
    po.threshold_test = true;
    po.threshold_min_dps = 0.1;
    r.plan = make_series_plan(po);
    r.log = simulate(r.plan, r.device, SimOptions(11));
    r.means = segment(r.log, &r.plan).table;
    return r;
  }();
  return run;
}

// Noise of one plateau mean, deg/s: the largest sd / sqrt(n) of the table, doubled for the
// correlation the low-pass filter leaves between samples.
double mean_noise(const PlateauTable& t) {
  double s = 0;
  for (const Plateau& p : t.rows) s = std::max(s, p.raw_sd_dps.maxCoeff() / std::sqrt(static_cast<double>(p.n)));
  return 2 * s;
}

TEST(Metrics, RecoverScaleFactorNonlinearityAsymmetryBiasAndCrossAxis) {
  const FigureRun& run = figures_run();
  const Metrics m = compute_metrics(run.means, &run.log);
  const double sigma = mean_noise(run.means);
  std::vector<double> rates;
  for (const PlanStep& s : run.plan.steps)
    if (s.frame == Frame::outer) rates.push_back(s.rate_dps);
  const Eigen::VectorXd line = expected_fit(rates, false), two = expected_fit(rates, true);
  double sxx = 0, max_res = 0;
  for (double x : rates)
    if (x == 0 || std::abs(x) > kThreshold) {
      sxx += x * x;
      max_res = std::max(max_res, std::abs(response(x) - line[0] - line[1] * x));
    }
  const Eigen::Matrix3d& S = run.device.gyro.scale_misalignment;
  for (int i = 0; i < 3; ++i) {
    const AxisMetrics& a = m.axes[static_cast<std::size_t>(i)];
    const double K = S(i, i) * line[1], slope_sigma = sigma / std::sqrt(sxx);
    EXPECT_NEAR(a.scale_factor, K, 5 * slope_sigma) << i;
    // The curvature of the cubic: about 2500 ppm of full scale at 200 deg/s here.
    const double fso = std::abs(K) * 200.0;
    ASSERT_GT(max_res / (std::abs(line[1]) * 200.0) * 1e6, 1000.0) << "fixture: the cubic must bend the curve";
    EXPECT_NEAR(a.nonlinearity_ppm, max_res * S(i, i) / fso * 1e6, 5 * sigma / fso * 1e6) << i;
    EXPECT_LT(a.nonlinearity_rms_ppm, a.nonlinearity_ppm);
    EXPECT_NEAR(a.asymmetry_ppm, (two[1] - two[2]) / line[1] * 1e6, 5 * std::sqrt(2.0) * 2 * slope_sigma / K * 1e6)
        << i;
    EXPECT_NEAR(a.asymmetry_ppm, kAsym * 1e6, 200) << i;  // the device's own figure
    // Bias: the gyro's, referred to the input; the line's intercept also holds the response's own
    // offset (the asymmetry's even part).
    EXPECT_NEAR(a.bias_fit_dps, (run.device.gyro.bias_dps[i] + S(i, i) * line[0]) / K, 5 * sigma) << i;
    EXPECT_NEAR(a.bias_zero_dps, run.device.gyro.bias_dps[i] / K, 5 * sigma) << i;
    // Cross-axis: S_ij / S_ii of the device (every axis has the same response).
    for (int j = 0; j < 3; ++j) {
      if (j == i) {
        EXPECT_TRUE(std::isnan(a.cross_axis_percent[j]));
        continue;
      }
      EXPECT_NEAR(a.cross_axis_percent[j], S(i, j) / S(i, i) * 100, 100 * 5 * slope_sigma / K) << i << j;
    }
  }
}

TEST(Metrics, ThresholdIsTheSmallestTestedRateAboveTheBlindZoneAndTheZoneIsReported) {
  const FigureRun& run = figures_run();
  const Metrics m = compute_metrics(run.means, &run.log);
  // R10 below 1 deg/s: ... 0.25, 0.315, ...; the device is blind at 0.3 and below.
  for (const AxisMetrics& a : m.axes) {
    EXPECT_DOUBLE_EQ(a.threshold_pos_dps, 0.315) << a.axis;
    EXPECT_DOUBLE_EQ(a.threshold_neg_dps, 0.315) << a.axis;
    EXPECT_DOUBLE_EQ(a.threshold_dps, 0.315);
    EXPECT_FALSE(a.threshold_upper_bound);
    const std::vector<double> blind = {-0.25, -0.2, -0.16, -0.125, -0.1, 0.1, 0.125, 0.16, 0.2, 0.25};
    EXPECT_EQ(a.not_sensed_dps, blind) << a.axis;
  }
  const std::string table = metrics_table(m);
  EXPECT_NE(table.find("x axis does not sense"), std::string::npos);
  const Json j = metrics_to_json(m);
  EXPECT_EQ(j["y"]["threshold_dps"].get<double>(), 0.315);
  EXPECT_EQ(j["z"]["not_sensed_dps"].size(), 10u);
  for (const char* key : {"scale_factor", "nonlinearity_ppm", "asymmetry_ppm", "bias_dps", "threshold_dps",
                          "cross_axis_percent", "bias_stability_10s_dph", "bias_stability_100s_dph"})
    EXPECT_TRUE(j["x"].contains(key)) << key;
}

TEST(Metrics, BiasStabilityOfWhiteNoiseFallsAsTheSquareRootOfTheAveragingTime) {
  // White rate noise N (deg/s/sqrt(Hz)) averaged over T s has sigma N / sqrt(T); the sample sd
  // of n averages scatters by about 1 / sqrt(2 (n - 1)) of itself: allow 4 of those.
  const FigureRun& run = figures_run();
  const Metrics m = compute_metrics(run.means, &run.log);
  for (const AxisMetrics& a : m.axes) {
    for (const StabilityFigure* f : {&a.bias_stability_10s, &a.bias_stability_100s}) {
      ASSERT_GE(f->averages, 19u);  // 2000 s less the settling at each end
      const double expected = kNoise / std::sqrt(f->window_s) / std::abs(a.scale_factor) * 3600.0;
      const double rel = 4.0 / std::sqrt(2.0 * static_cast<double>(f->averages - 1));
      EXPECT_NEAR(f->sigma_dph, expected, rel * expected) << a.axis << " " << f->window_s;
    }
  }
  // Without the log there is no stability figure, and the note says why.
  const Metrics no_log = compute_metrics(run.means);
  EXPECT_TRUE(std::isnan(no_log.axes[0].bias_stability_10s.sigma_dph));
  EXPECT_NE(metrics_table(no_log).find("give the log"), std::string::npos);
}

TEST(Metrics, ResolutionOfAQuantisedGyroIsTheStepThatCrossesTheNextLevel) {
  // No noise, unit scale, no bias, output quantised to 0.05 deg/s: at a base of 10.01 deg/s the
  // output reads 10.00 until the input passes 10.025, so increments below 0.015 deg/s give no
  // output change and 0.016 (R10) and above give at least half the expected change.
  DeviceProfile d = test::clean_device();
  d.gyro.noise_density_dps_rthz.setConstant(0);
  d.gyro.bias_dps.setZero();
  d.gyro.scale_misalignment.setIdentity();
  d.gyro.lsb_per_dps = 20;
  SeriesPlanOptions po;
  po.series = Series::R10;
  po.max_dps = 20;
  po.frames = {Frame::outer};
  po.timing.hold_s = 10;
  po.timing.rest_s = 2;
  po.resolution_base_dps = 10.01;
  po.resolution_min_step_dps = 0.001;
  po.resolution_max_step_dps = 0.1;
  const RatePlan plan = make_series_plan(po);
  const PlateauTable means = segment(simulate(plan, d, SimOptions(1)), &plan).table;
  const Metrics m = compute_metrics(means);
  const AxisMetrics& x = m.axes[0];
  EXPECT_EQ(x.resolution_base_dps, 10.01);
  EXPECT_EQ(x.resolution_steps, 21u);  // R10 from 0.001 to 0.1
  EXPECT_DOUBLE_EQ(x.resolution_dps, 0.016);
  EXPECT_FALSE(x.resolution_upper_bound);
  // Told the base explicitly, the same; a base without increments is reported.
  MetricsOptions o;
  o.resolution_base_dps = 10.01;
  EXPECT_DOUBLE_EQ(compute_metrics(means, nullptr, o).axes[0].resolution_dps, 0.016);
  o.resolution_base_dps = 16;
  const Metrics none = compute_metrics(means, nullptr, o);
  EXPECT_EQ(none.axes[0].resolution_steps, 0u);
  EXPECT_NE(metrics_table(none).find("no increments"), std::string::npos);
  // One frame only: the other axes are reported as missing, not invented.
  EXPECT_TRUE(std::isnan(m.axes[1].scale_factor));
  EXPECT_NE(metrics_table(m).find("y axis: 0 zero-rate"), std::string::npos);
}

}  // namespace
}  // namespace gyrocal
