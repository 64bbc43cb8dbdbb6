// gyrocal stats: the statistics of a log, streamed or in memory, and of each rest.
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/log_stats.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/sim/handheld.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(LogStats, AStaticLogsMeansAreItsBiasesStreamedOrInMemory) {
  const DeviceProfile d = test::clean_device();  // white noise and quantisation only
  const RateLog log = simulate(make_static_plan(600), d, SimOptions(2));
  const auto dir = test::temp_dir("stats");
  const std::string path = (dir / "static.csv").string();
  write_log(path, log);
  const LogStats streamed = log_stats(path);
  const LogStats memory = log_stats(read_log(path));
  ASSERT_EQ(streamed.channels.size(), memory.channels.size());
  EXPECT_EQ(streamed.rows, log.rows());
  for (std::size_t c = 0; c < streamed.channels.size(); ++c) {
    EXPECT_EQ(streamed.channels[c].name, memory.channels[c].name);
    EXPECT_NEAR(streamed.channels[c].s.mean, memory.channels[c].s.mean, 1e-12);
    EXPECT_EQ(streamed.channels[c].min, memory.channels[c].min);
  }
  // The mean against a plain sum, and the SD against the two-pass formula.
  const std::vector<double>& gx = log.raw_dps(0);
  double sum = 0, ss = 0;
  for (double v : gx) sum += v;
  const double mean = sum / static_cast<double>(gx.size());
  for (double v : gx) ss += (v - mean) * (v - mean);
  EXPECT_NEAR(streamed.channels[0].s.mean, mean, 1e-9);
  EXPECT_NEAR(streamed.channels[0].s.sd(), std::sqrt(ss / static_cast<double>(gx.size() - 1)), 1e-9);
  // The bias at rest: the device's, within 5 of the white noise's standard errors.
  EXPECT_NEAR(streamed.channels[0].s.mean, d.gyro.bias_dps[0], 5 * streamed.channels[0].standard_error());
  EXPECT_GT(streamed.channels[0].standard_error(), 0.0);
  const Json j = log_stats_json(streamed);
  EXPECT_EQ(j["format"], "gyrocal.stats/1");
  EXPECT_NEAR(j["channels"]["gx"]["mean_dps"].get<double>(), mean, 1e-9);
  EXPECT_TRUE(j["channels"].contains("temp"));
  EXPECT_NE(log_stats_table(streamed).find("deg/s"), std::string::npos);
}

TEST(LogStats, EachRestOfAHandHeldSession) {
  ProcedureOptions po;
  po.kind = ProcedureKind::ferraris;
  const Procedure p = make_procedure(po);
  const RateLog log = simulate_handheld(p, load_device("mpu6050-hand"), HandheldOptions{});
  const std::vector<RestStats> rests = rest_stats(log);
  ASSERT_EQ(rests.size(), p.poses());
  for (const RestStats& r : rests) {
    const StaticInterval same = interval_of(log, r.interval.first, r.interval.last);
    EXPECT_NEAR(r.channels[0].s.mean, same.gyro_mean_dps[0], 1e-9);
    EXPECT_NEAR(r.channels[5].s.mean, same.accel_mean_mps2[2], 1e-9);
    EXPECT_EQ(r.channels[0].s.n, r.interval.samples());
  }
  EXPECT_EQ(log_stats_json(log_stats(log), &rests)["rests"].size(), rests.size());
}

}  // namespace
}  // namespace gyrocal
