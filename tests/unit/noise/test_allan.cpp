#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/noise/allan.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

PhaseSeries phase_of(const std::vector<double>& y, double tau0) {
  PhaseSeries x(tau0);
  x.append(y.data(), y.size());
  return x;
}

TEST(Allan, Nbs14ReferenceValues) {
  // NIST SP 1065 (Riley 2008), Table 31: the 9-point NBS14 frequency data set, tau0 = 1 s.
  const std::vector<double> y = {892, 809, 823, 798, 671, 644, 883, 903, 677};
  const PhaseSeries x = phase_of(y, 1.0);
  AllanOptions o;
  o.kind = AllanKind::plain;
  const auto plain = allan_deviation(x, {1, 2}, o);
  ASSERT_EQ(plain.size(), 2u);
  EXPECT_NEAR(plain[0].dev, 91.22945, 5e-5);
  EXPECT_NEAR(plain[1].dev, 115.8082, 5e-4);
  o.kind = AllanKind::overlapping;
  const auto over = allan_deviation(x, {1, 2}, o);
  EXPECT_NEAR(over[0].dev, 91.22945, 5e-5);
  EXPECT_NEAR(over[1].dev, 85.95287, 5e-5);
  EXPECT_EQ(over[0].terms, 8u);
  EXPECT_EQ(over[1].terms, 6u);
  for (const AllanPoint& p : over) {
    EXPECT_LT(p.dev_low, p.dev);
    EXPECT_GT(p.dev_high, p.dev);
  }
  // Modified at m = 1 equals the Allan deviation.
  o.kind = AllanKind::modified;
  EXPECT_NEAR(allan_deviation(x, {1}, o)[0].dev, 91.22945, 5e-5);
}

TEST(Allan, ModifiedDeviationMatchesItsDefinitionTermByTerm) {
  Rng rng(4, Stream::user);
  std::vector<double> y(300);
  for (double& v : y) v = rng.normal();
  const PhaseSeries x = phase_of(y, 0.5);
  const double* p = x.phase();
  AllanOptions o;
  o.kind = AllanKind::modified;
  for (std::size_t m : {2u, 5u, 17u}) {
    double s = 0;
    const std::size_t N = x.size();
    for (std::size_t j = 0; j + 3 * m <= N; ++j) {  // j = 0 .. N - 3m, N phase points
      double inner = 0;
      for (std::size_t i = j; i < j + m; ++i) inner += p[i + 2 * m] - 2 * p[i + m] + p[i];
      s += inner * inner;
    }
    const double tau = 0.5 * static_cast<double>(m);
    const double expected = std::sqrt(s / (2.0 * m * m * tau * tau * static_cast<double>(N - 3 * m + 1)));
    EXPECT_NEAR(allan_deviation(x, {m}, o)[0].dev, expected, 1e-12 * expected) << m;
  }
}

TEST(Allan, PhaseBuiltInBlocksIsTheSameAsAtOnce) {
  Rng rng(5, Stream::user);
  std::vector<double> y(10000);
  for (double& v : y) v = 3.0 + rng.normal();
  PhaseSeries blocks(0.01);
  blocks.append(y.data(), 777);
  blocks.append(y.data() + 777, y.size() - 777);
  EXPECT_EQ(blocks.samples(), y.size());
  const auto a = allan_deviation(blocks, allan_clusters(y.size(), "octave"));
  PhaseSeries once(0.01);
  std::vector<double> shifted = y;  // a constant offset does not change any deviation
  for (double& v : shifted) v += 100.0;
  once.append(shifted.data(), shifted.size());
  const auto b = allan_deviation(once, allan_clusters(y.size(), "octave"));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(a[k].dev, b[k].dev, 1e-9 * a[k].dev);
  // One thread or many: the same numbers.
  AllanOptions one;
  one.threads = 1;
  const auto c = allan_deviation(blocks, allan_clusters(y.size(), "octave"), one);
  for (std::size_t k = 0; k < a.size(); ++k) EXPECT_NEAR(a[k].dev, c[k].dev, 1e-12 * a[k].dev);
}

TEST(Allan, OneThreadOrManyGiveTheSameBitsOnALongLog) {
  // Long enough for every sum to be cut into chunks (2^18 terms and more) and for the phase to be
  // integrated in pieces (a block of 2^20 samples and more).
  Rng rng(6, Stream::user);
  std::vector<double> y((std::size_t(1) << 20) + 12345);
  for (double& v : y) v = 0.5 + 0.01 * rng.normal();
  AllanOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const std::vector<std::size_t> clusters = {1, 3, 64, 1000};
  PhaseSeries a(0.001), b(0.001);
  a.append(y.data(), y.size());                                 // one large block: integrated on all cores
  for (std::size_t first = 0; first < y.size(); first += 4096)  // small blocks: on the caller's thread
    b.append(y.data() + first, std::min<std::size_t>(4096, y.size() - first));
  for (AllanKind kind : {AllanKind::overlapping, AllanKind::modified}) {
    one.kind = two.kind = kind;
    const auto c1 = allan_deviation(a, clusters, one), c2 = allan_deviation(a, clusters, two);
    ASSERT_EQ(c1.size(), clusters.size());
    for (std::size_t k = 0; k < c1.size(); ++k) {
      EXPECT_EQ(c1[k].dev, c2[k].dev) << "m " << clusters[k];  // exactly: the chunks do not depend on threads
      const double blocks = allan_deviation(b, {clusters[k]}, one)[0].dev;
      EXPECT_NEAR(blocks, c1[k].dev, 1e-9 * c1[k].dev) << "m " << clusters[k];
    }
  }
}

TEST(Allan, OfALogFileStreamsItAndSplitsItAtGaps) {
  const auto dir = test::temp_dir("allan-log");
  std::string text = "t,gx,gy,gz,ax,ay,az\n";
  Rng rng(7, Stream::user);
  std::vector<double> gx;
  for (int r = 0; r < 5000; ++r) {
    gx.push_back(0.1 * rng.normal());
    text += std::to_string(0.01 * r) + "," + std::to_string(gx.back()) + ",0,0,0,0,9.8\n";
  }
  test::write_file(dir / "static.csv", text);
  AllanLogOptions o;
  o.extra = AllanKind::modified;
  const AllanLog result = allan_of_log((dir / "static.csv").string(), o);
  EXPECT_EQ(result.rows, 5000u);
  EXPECT_NEAR(result.tau0_s, 0.01, 1e-12);
  ASSERT_EQ(result.columns.size(), 6u);  // the accelerometer comes along
  EXPECT_EQ(result.columns[0].name, "gx");
  EXPECT_TRUE(result.columns[3].accelerometer);
  EXPECT_EQ(result.columns[0].extra_kind, AllanKind::modified);
  // The same curve as the series in memory (the file holds the values to 6 decimals).
  const RateLog log = read_log((dir / "static.csv").string());
  PhaseSeries x(0.01);
  x.append(log.raw_dps(0).data(), log.rows());
  const auto expected = allan_deviation(x, allan_clusters(5000, "octave"));
  ASSERT_EQ(result.columns[0].adev.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k)
    EXPECT_NEAR(result.columns[0].adev[k].dev, expected[k].dev, 1e-9 * expected[k].dev);
  // A sample missing at row 3000 (file line 3002) is a gap: the log splits there into stretches of
  // 3000 and 1999 samples, whose squared differences are pooled (the default), or the longest is
  // taken alone.
  std::string gap;
  std::size_t line = 0, at = 0;
  while (line < 3001) at = text.find('\n', at) + 1, ++line;
  gap = text.substr(0, at) + text.substr(text.find('\n', at) + 1);
  test::write_file(dir / "gap.csv", gap);
  const AllanLog split = allan_of_log((dir / "gap.csv").string());
  EXPECT_EQ(split.stretches, 2u);
  EXPECT_EQ(split.rows, 4999u);
  EXPECT_NE(split.timing.find("1 gap"), std::string::npos) << split.timing;
  PhaseSeries a(0.01), b(0.01);
  a.append(gx.data(), 3000);
  b.append(gx.data() + 3001, 1999);
  const auto one = allan_deviation(a, {1, 4}), two = allan_deviation(b, {1, 4});
  const auto pooled = [&](std::size_t k) {
    return std::sqrt((one[k].dev * one[k].dev * static_cast<double>(one[k].terms) +
                      two[k].dev * two[k].dev * static_cast<double>(two[k].terms)) /
                     static_cast<double>(one[k].terms + two[k].terms));
  };
  // The file holds 6 decimals of each value: the pooled curve within that of the series in memory.
  EXPECT_NEAR(split.columns[0].adev[0].dev, pooled(0), 1e-6 * pooled(0));
  EXPECT_NEAR(split.columns[0].adev[2].dev, pooled(1), 1e-6 * pooled(1));
  EXPECT_EQ(split.columns[0].adev[0].terms, one[0].terms + two[0].terms);
  EXPECT_GT(split.columns[0].adev[0].edf, one[0].edf);
  AllanLogOptions longest;
  longest.gaps = AllanGaps::longest;
  const AllanLog alone = allan_of_log((dir / "gap.csv").string(), longest);
  EXPECT_EQ(alone.stretches, 1u);
  EXPECT_EQ(alone.rows, 3000u);
  EXPECT_NEAR(alone.columns[0].adev[0].dev, one[0].dev, 1e-6 * one[0].dev);
  // A log too short for 5 octaves is refused, not analysed (63 samples).
  std::string short_text = "t,gx,gy,gz\n";
  for (int r = 0; r < 63; ++r) short_text += std::to_string(0.01 * r) + ",0.1,0,0\n";
  test::write_file(dir / "short.csv", short_text);
  test::expect_error([&] { allan_of_log((dir / "short.csv").string()); }, {"63 samples", "needs 64 or more"});
  // The noise terms come from one grid whatever the curve shown: octave, decade or every tau.
  AllanLogOptions every;
  every.taus = "all";
  // A run that will take long is told of before it starts: here above a million squared
  // differences (2499 taus of 5000 samples: 6.2 million a column), by default above 10^12.
  std::vector<std::string> told;
  every.warn_now = [&](const std::string& w) { told.push_back(w); };
  every.slow_terms = 1e6;
  const AllanLog all = allan_of_log((dir / "static.csv").string(), every);
  ASSERT_EQ(told.size(), 1u);
  EXPECT_NE(told[0].find("--taus all: 2499 taus over up to 5000 samples of 6 columns"), std::string::npos) << told[0];
  EXPECT_NE(told[0].find("taus x samples"), std::string::npos);
  every.slow_terms = 1e12;
  (void)allan_of_log((dir / "static.csv").string(), every);
  EXPECT_EQ(told.size(), 1u);
  EXPECT_EQ(all.columns[0].adev.size(), 2499u);
  EXPECT_EQ(all.columns[0].terms.white.value, result.columns[0].terms.white.value);
  EXPECT_EQ(all.columns[0].terms.fit_white, result.columns[0].terms.fit_white);
  EXPECT_EQ(all.columns[0].terms.bias_instability.value, result.columns[0].terms.bias_instability.value);
  AllanLogOptions bad;
  bad.taus = "weekly";
  test::expect_error([&] { allan_of_log((dir / "static.csv").string(), bad); }, {"--taus"}, ErrorKind::usage);
}

// Jittery timestamps (PC time over a serial link): the sample index is the clock at the nominal
// rate, the median interval or --rate-hz, which is refused when the median is more than 1 % away;
// the jitter is reported. A rotating log is warned of.
TEST(Allan, RateFromTheSampleIndexAndLogsThatAreNotStatic) {
  const auto dir = test::temp_dir("allan-jitter");
  std::string text = "t,gx,gy,gz\n";
  Rng rng(8, Stream::user);
  for (int r = 0; r < 4000; ++r)
    text += std::to_string(0.01 * r + 0.003 * rng.uniform()) + "," + std::to_string(0.1 * rng.normal()) + ",0,0\n";
  test::write_file(dir / "jitter.csv", text);
  const AllanLog median = allan_of_log((dir / "jitter.csv").string());
  EXPECT_EQ(median.rows, 4000u);
  EXPECT_EQ(median.stretches, 1u);
  EXPECT_NEAR(median.tau0_s, 0.01, 2e-4);
  EXPECT_NE(median.timing.find("jitter"), std::string::npos);
  AllanLogOptions o;
  o.rate_hz = 100;
  const AllanLog result = allan_of_log((dir / "jitter.csv").string(), o);
  EXPECT_EQ(result.rows, 4000u);
  EXPECT_DOUBLE_EQ(result.tau0_s, 0.01);
  EXPECT_TRUE(result.warnings.empty());
  o.rate_hz = 102;
  test::expect_error([&] { allan_of_log((dir / "jitter.csv").string(), o); }, {"--rate-hz 102", "more than 1 %"});
  // A turn of 30 deg/s in the middle: the one-second means span it.
  std::string turning = "t,gx,gy,gz\n";
  for (int r = 0; r < 4000; ++r)
    turning += std::to_string(0.01 * r) + "," + std::to_string((r > 2000 && r < 2500 ? 30 : 0) + 0.1 * rng.normal()) +
               ",0,0\n";
  test::write_file(dir / "turning.csv", turning);
  const AllanLog turned = allan_of_log((dir / "turning.csv").string());
  ASSERT_EQ(turned.warnings.size(), 1u);
  EXPECT_NE(turned.warnings[0].find("is this log static?"), std::string::npos);
}

// The real case of a coarsely quantised sensor: the fitted model lay 15 times above the curve at
// the shortest tau. Here a white noise of 0.01 quantised in steps of 0.05 over a slow wander; the
// fit must follow every point of the stretch it reports within its widened interval.
TEST(Allan, TheFittedModelExplainsTheStretchItReports) {
  Rng rng(9, Stream::user);
  std::vector<double> y;
  double wander = 0;
  for (int r = 0; r < 200000; ++r) {
    wander += 0.0005 * rng.normal();
    y.push_back(0.05 * std::round((wander + 0.01 * rng.normal()) / 0.05));
  }
  PhaseSeries x(0.01);
  x.append(y.data(), y.size());
  const auto c = allan_deviation(x, allan_clusters(y.size(), "octave"));
  const NoiseTerms t = noise_terms(c);
  ASSERT_LT(t.fit_from_tau_s, t.fit_to_tau_s);
  std::size_t inside = 0;
  for (const AllanPoint& p : c) {
    if (p.tau_s < t.fit_from_tau_s || p.tau_s > t.fit_to_tau_s) continue;
    ++inside;
    const double m = t.model_dev(p.tau_s);
    EXPECT_GE(m, p.dev_low / kFitAllowance) << "tau " << p.tau_s;
    EXPECT_LE(m, p.dev_high * kFitAllowance) << "tau " << p.tau_s;
  }
  EXPECT_GE(inside, 4u);
  if (t.fit_from_tau_s > c.front().tau_s || t.fit_to_tau_s < c.back().tau_s) {
    EXPECT_NE(t.fit_note.find("leaves out"), std::string::npos);
  }
}

TEST(Allan, ClusterSpacings) {
  EXPECT_EQ(allan_clusters(20, "octave"), (std::vector<std::size_t>{1, 2, 4, 8}));
  EXPECT_EQ(allan_clusters(250, "decade"), (std::vector<std::size_t>{1, 2, 5, 10, 20, 50, 100}));
  EXPECT_EQ(allan_clusters(9, "all"), (std::vector<std::size_t>{1, 2, 3, 4}));
  EXPECT_EQ(allan_clusters(2001, "4"),
            (std::vector<std::size_t>{1, 2, 3, 6, 10, 18, 32, 56, 100, 178, 316, 562, 1000}));
  test::expect_error([] { allan_clusters(100, "weekly"); }, {"--taus", "octave"}, ErrorKind::usage);
  test::expect_error([] { allan_clusters(2, "octave"); }, {"3 or more samples"});
}

// A static log of a gyro with one kind of noise only: no filter, no quantisation, no bias drift.
DeviceProfile quiet_device() {
  DeviceProfile d = test::clean_device();
  d.gyro.noise_density_dps_rthz.setConstant(0);
  d.gyro.lowpass_hz = 0;
  d.gyro.lsb_per_dps = 0;
  d.gyro.internal_rate_hz = d.gyro.sample_rate_hz;  // without a filter, decimation would alias the noise
  return d;
}

std::vector<AllanPoint> static_adev(
    const DeviceProfile& d, double hours, std::uint64_t seed, double confidence, int axis = 0) {
  RatePlan plan;
  plan.rest_s = 0;
  plan.steps.push_back({Frame::outer, 0.0, hours * 3600.0});
  const RateLog log = simulate(plan, d, SimOptions(seed));
  const PhaseSeries x = phase_of(log.raw_dps(axis), 1.0 / d.gyro.sample_rate_hz);
  AllanOptions o;
  o.confidence = confidence;
  return allan_deviation(x, allan_clusters(log.rows(), "octave"), o);
}

TEST(Allan, WhiteNoiseIsRecoveredWithinTheInterval) {
  DeviceProfile d = quiet_device();
  d.gyro.noise_density_dps_rthz.setConstant(0.01);
  const auto c = static_adev(d, 1.0, 3, 0.999);
  for (const AllanPoint& p : c) {
    const double truth = 0.01 / std::sqrt(p.tau_s);  // IEEE Std 952: sigma = N / sqrt(tau)
    if (p.edf < 3) continue;
    EXPECT_GE(truth, p.dev_low) << p.tau_s;
    EXPECT_LE(truth, p.dev_high) << p.tau_s;
    if (p.tau_s < 100) {
      EXPECT_EQ(p.alpha, 0) << p.tau_s;  // identified as white FM
    }
  }
  const NoiseTerms t = noise_terms(c);
  ASSERT_TRUE(t.white.value);
  EXPECT_NEAR(*t.white.value, 0.01, 0.01 * 0.01);
  EXPECT_NEAR(t.fit_white, 0.01, 0.01 * 0.01);
  EXPECT_FALSE(t.random_walk.value);  // none there, and the reading says so
  EXPECT_NE(t.random_walk.note.find("+0.5"), std::string::npos);
}

TEST(Allan, RateRandomWalkIsRecoveredWithinTheInterval) {
  DeviceProfile d = quiet_device();
  d.gyro.rate_random_walk_dps_rts = 1e-3;
  const auto c = static_adev(d, 1.0, 4, 0.999);
  for (const AllanPoint& p : c) {
    if (p.edf < 3 || p.tau_s < 0.05) continue;           // the walk is stepped at the output rate
    const double truth = 1e-3 * std::sqrt(p.tau_s / 3);  // sigma = K sqrt(tau / 3)
    EXPECT_GE(truth, p.dev_low) << p.tau_s;
    EXPECT_LE(truth, p.dev_high) << p.tau_s;
  }
  const NoiseTerms t = noise_terms(c);
  ASSERT_TRUE(t.random_walk.value);
  // The reading at 3 s rests on points of some thousand degrees of freedom: a few percent.
  EXPECT_NEAR(*t.random_walk.value, 1e-3, 0.05e-3);
}

TEST(Allan, BiasInstabilityIsTheFlickerFloor) {
  // The simulator's flicker floor B (Gauss-Markov processes from 1 s to 3000 s): the curve's
  // minimum / 0.664 is B, up to the ripple of two processes per decade and the interval.
  DeviceProfile d = quiet_device();
  d.gyro.noise_density_dps_rthz.setConstant(0.002);
  d.gyro.bias_instability_dps.setConstant(0.003);
  const auto c = static_adev(d, 6.0, 5, 0.683);
  const NoiseTerms t = noise_terms(c);
  ASSERT_TRUE(t.bias_instability.value);
  EXPECT_FALSE(t.bias_instability.upper_bound);
  EXPECT_GT(t.bias_instability.tau_s, 10.0);
  EXPECT_NEAR(*t.bias_instability.value, 0.003, 0.15 * 0.003);
  EXPECT_NEAR(t.fit_bias_instability, 0.003, 0.15 * 0.003);
}

TEST(Allan, ShortLogsSayWhatTheyCannotSupport) {
  DeviceProfile d = quiet_device();
  d.gyro.noise_density_dps_rthz.setConstant(0.005);
  const auto c = static_adev(d, 0.05, 6, 0.683);  // 3 minutes
  AllanColumn col;
  col.name = "gx";
  col.rate_hz = d.gyro.sample_rate_hz;
  col.samples = 18000;
  col.adev = c;
  col.terms = noise_terms(c);
  EXPECT_TRUE(col.terms.white.value);
  EXPECT_FALSE(col.terms.random_walk.value);
  EXPECT_TRUE(col.terms.bias_instability.upper_bound);  // white noise still falling at the end
  const Json j = allan_to_json({col});
  EXPECT_TRUE(j["gx"]["rate_random_walk_dps_rts"].is_null());
  EXPECT_EQ(j["gx"]["tau_s"].size(), c.size());
  EXPECT_TRUE(j["gx"].contains("noise_density_dps_rthz") && j["gx"].contains("bias_instability_dph"));
  EXPECT_FALSE(j["gx"]["notes"].empty());
  const std::string table = allan_table({col});
  EXPECT_EQ(table.find("nan"), std::string::npos);
  EXPECT_NE(table.find("the longest tau with 3 or more degrees of freedom"), std::string::npos) << table;
  // The noise file holds both sensors' noise: a gyro alone is refused, saying why.
  test::expect_error([&] { kalibr_imu_yaml({col}, "/imu0"); }, {"no ax,ay,az", "accelerometer"});
  AllanColumn acc = col;
  acc.name = "ax";
  acc.accelerometer = true;
  acc.terms.random_walk.value = 1e-4;
  // Without a random walk: strict refuses; otherwise the upper bound from the longest tau,
  // dev_high sqrt(3 / tau), marked as a bound and warned of.
  col.terms.fit_random_walk = 0;
  test::expect_error([&] { kalibr_imu_yaml({col, acc}, "/imu0", true); }, {"gx", "too short"});
  std::vector<std::string> warnings;
  const std::string bounded = kalibr_imu_yaml({col, acc}, "/imu0", false, &warnings);
  const double bound_rad = c.back().dev_high * std::sqrt(3.0 / c.back().tau_s) * kDegToRad;
  EXPECT_NE(bounded.find(fmt::format("gyroscope_random_walk: {:.6e}", bound_rad)), std::string::npos) << bounded;
  EXPECT_NE(bounded.find("upper bound"), std::string::npos);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("upper bound"), std::string::npos);
  // At the longest tau, the bound's own deviation K sqrt(tau / 3) is the interval's top.
  EXPECT_NEAR(bound_rad / kDegToRad * std::sqrt(c.back().tau_s / 3), c.back().dev_high, 1e-12 * c.back().dev_high);
  // With it; the log's ROS topic, or a placeholder said to be one.
  col.terms.random_walk.value = 2e-5;
  const std::string yaml = kalibr_imu_yaml({col, acc}, "/imu/data_raw");
  EXPECT_NE(yaml.find("gyroscope_noise_density:"), std::string::npos);
  EXPECT_NE(yaml.find("gyroscope_random_walk: 3.490659e-07"), std::string::npos);  // 2e-5 deg/s^2/sqrt(Hz) in rad
  EXPECT_NE(yaml.find("accelerometer_random_walk: 1.000000e-04"), std::string::npos);
  EXPECT_NE(yaml.find("rostopic: /imu/data_raw\n"), std::string::npos);
  EXPECT_NE(yaml.find("update_rate: 100"), std::string::npos);
  EXPECT_NE(kalibr_imu_yaml({col, acc}, "").find("rostopic: /imu0   # a placeholder"), std::string::npos);
}

TEST(Allan, DegreesOfFreedomFollowTheTable) {
  // SP 1065 Table 5 at N = 1025 phase points: white FM at m = 1, random-walk FM at m = 100.
  EXPECT_NEAR(allan_edf(0, 1, 1025), (3.0 * 1024 / 2 - 2.0 * 1023 / 1025) * 4 / 9, 1e-9);
  EXPECT_NEAR(allan_edf(-2, 100, 1025), 1023.0 / (100 * 1022.0 * 1022) * (1024.0 * 1024 - 300 * 1024 + 40000), 1e-9);
  EXPECT_NEAR(allan_edf(2, 10, 1025), 1026.0 * 1005 / (2 * 1015), 1e-9);
  EXPECT_GE(allan_edf(-1, 400, 1025), 1.0);
}

}  // namespace
}  // namespace gyrocal
