#include <algorithm>
#include <cmath>
#include <filesystem>

#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

RatePlan short_series_plan() {
  SeriesPlanOptions o;
  o.timing.hold_s = 20;
  return make_series_plan(o);
}

RateLog without_true_rate(RateLog log) {
  for (const char* name : {"wx", "wy", "wz"}) {
    const int i = log.index(name);
    log.names.erase(log.names.begin() + i);
    log.columns.erase(log.columns.begin() + i);
  }
  return log;
}

// Every setting is checked before a log is read, naming what is wrong.
TEST(Segment, SettingsOutOfRangeAreUsageErrors) {
  const auto bad = [](auto change, const char* text) {
    SegmentOptions o;
    change(o);
    test::expect_error([&] { o.validate(); }, {text}, ErrorKind::usage);
  };
  bad([](SegmentOptions& o) { o.min_hold_s = NAN; }, "shortest plateau");
  bad([](SegmentOptions& o) { o.min_hold_s = -1; }, "shortest plateau");
  bad([](SegmentOptions& o) { o.rate_tolerance_dps = 0; }, "true-rate tolerance");
  bad([](SegmentOptions& o) { o.settle_s = INFINITY; }, "settle margin");
  bad([](SegmentOptions& o) { o.full_scale_dps = INFINITY; }, "full scale");
  SegmentOptions good;
  EXPECT_NO_THROW(good.validate());
}

TEST(Segment, TrueRateColumnsGiveOnePlateauPerStep) {
  const RatePlan plan = short_series_plan();
  const DeviceProfile d = test::clean_device();
  const RateLog log = simulate(plan, d);
  SegmentOptions o;
  const SegmentResult r = segment(log, nullptr, o);
  EXPECT_EQ(r.method, SegmentMethod::true_rate);
  ASSERT_EQ(r.table.rows.size(), plan.steps.size());
  for (std::size_t k = 0; k < plan.steps.size(); ++k) {
    const Plateau& p = r.table.rows[k];
    EXPECT_EQ(p.axis, axis_index(plan.steps[k].frame)) << k;
    EXPECT_EQ(p.rate_dps, plan.steps[k].rate_dps) << k;
    EXPECT_EQ(p.true_dps[p.axis], plan.steps[k].rate_dps) << k;
    // The hold less the settle margin at each end, at 100 Hz (zero-rate runs also take in the rests).
    if (plan.steps[k].rate_dps != 0) {
      EXPECT_NEAR(static_cast<double>(p.n), (20 - 2 * o.settle_s) * 100, 2) << k;
    }
  }
}

TEST(Segment, PlanTimingAloneFindsTheSamePlateaus) {
  const RatePlan plan = short_series_plan();
  const DeviceProfile d = test::clean_device();
  const RateLog log = simulate(plan, d);
  const SegmentResult truth = segment(log, &plan);
  const SegmentResult blind = segment(without_true_rate(log), &plan);
  EXPECT_EQ(blind.method, SegmentMethod::plan_timing);
  ASSERT_EQ(blind.table.rows.size(), truth.table.rows.size());
  EXPECT_NEAR(blind.offset_s, 0.0, 0.05);
  EXPECT_NEAR(blind.clock_scale, 1.0, 1e-4);
  EXPECT_GE(blind.changes_matched, blind.changes_planned * 9 / 10);
  for (std::size_t k = 0; k < truth.table.rows.size(); ++k) {
    const Plateau &a = truth.table.rows[k], &b = blind.table.rows[k];
    EXPECT_EQ(a.axis, b.axis);
    EXPECT_EQ(a.rate_dps, b.rate_dps);
    // Nearly the same samples: the means agree to a fraction of their noise.
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.raw_dps[i], b.raw_dps[i], a.raw_sd_dps[i] / std::sqrt(double(a.n))) << k;
  }
}

TEST(Segment, PlanTimingWorksThroughTheBlindZone) {
  // The paper's device: blind at +-1 deg/s, erratic at +-1.6 (its wandering gain adds changes the
  // plan does not have). The plan still places every plateau, with no warning.
  const RatePlan plan = short_series_plan();
  const RateLog log = simulate(plan, load_device("paper"));
  const SegmentResult truth = segment(log, &plan);
  const SegmentResult blind = segment(without_true_rate(log), &plan);
  EXPECT_TRUE(blind.warnings.empty()) << blind.warnings.front();
  ASSERT_EQ(blind.table.rows.size(), plan.steps.size());
  EXPECT_NEAR(blind.offset_s, 0.0, 0.05);
  for (std::size_t k = 0; k < plan.steps.size(); ++k)
    EXPECT_NEAR(blind.table.rows[k].raw_dps[blind.table.rows[k].axis],
                truth.table.rows[k].raw_dps[truth.table.rows[k].axis], 0.05)
        << k;
}

TEST(Segment, PlanTimingFindsAShiftedAndStretchedLog) {
  const RatePlan plan = short_series_plan();
  RateLog log = without_true_rate(simulate(plan, test::clean_device()));
  // The logger started 37.3 s before the table, and its clock runs 50 ppm fast.
  for (double& t : log.column("t")) t = 37.3 + t * (1 + 50e-6);
  const SegmentResult r = segment(log, &plan);
  EXPECT_NEAR(r.offset_s, 37.3, 0.05);
  EXPECT_NEAR(r.clock_scale, 1 + 50e-6, 2e-5);
  EXPECT_EQ(r.table.rows.size(), plan.steps.size());
}

// D4 of the reliability campaign: a log whose clock runs at half speed gave means, a model and
// 35,000 deg/s errors. The plan must explain at least half of the planned and of the large
// detected rate changes, or the log is refused naming the likely cause.
TEST(Segment, APlanThatDoesNotExplainTheLogIsRefused) {
  const RatePlan plan = short_series_plan();
  RateLog log = without_true_rate(simulate(plan, test::clean_device()));
  for (double& t : log.column("t")) t *= 2;
  test::expect_error([&] { segment(log, &plan); }, {"explains too few", "clock scale", "--accept-plan-mismatch"});
  SegmentOptions o;
  o.accept_plan_mismatch = true;
  const SegmentResult r = segment(log, &plan, o);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings.front().find("segmented anyway"), std::string::npos);
  // A different plan on the right log.
  RateListPlanOptions v;
  v.rates_dps = {-1, 2, -3, 30};
  v.timing.hold_s = 20;
  const RatePlan other = make_rate_list_plan(v);
  const RateLog right = without_true_rate(simulate(plan, test::clean_device()));
  test::expect_error([&] { segment(right, &other); }, {"explains too few"});
}

TEST(Segment, SaturatedSamplesAreLeftOutWithAWarning) {
  RateListPlanOptions o;
  o.rates_dps = {100, 300};
  o.timing.hold_s = 20;
  const RatePlan plan = make_rate_list_plan(o);
  const RateLog log = simulate(plan, test::clean_device());
  const SegmentResult r = segment(log, &plan);
  ASSERT_EQ(r.table.rows.size(), 1u);  // the 300 deg/s plateau saturates entirely
  EXPECT_EQ(r.table.rows[0].rate_dps, 100);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("plateau 2"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("+300 deg/s"), std::string::npos) << r.warnings[0];
  EXPECT_NE(r.warnings[0].find("samples saturated at +-250 deg/s; plateau left out"), std::string::npos)
      << r.warnings[0];
  // A full scale at the 100 deg/s plateau's mean output saturates about half of its samples.
  SegmentOptions so;
  so.full_scale_dps = r.table.rows[0].raw_dps[0];
  const SegmentResult part = segment(log, &plan, so);
  ASSERT_FALSE(part.warnings.empty());
  EXPECT_NE(part.warnings[0].find("saturated samples"), std::string::npos) << part.warnings[0];
  EXPECT_LT(part.table.rows[0].n, r.table.rows[0].n);
}

TEST(Segment, BadInputIsRefusedClearly) {
  const RatePlan plan = short_series_plan();
  RateLog log = simulate(plan, test::clean_device());
  log.source = "cal.csv";
  test::expect_error([&] { segment(without_true_rate(log), nullptr); }, {"cal.csv", "no true-rate columns", "plan"});
  // A log that stops half-way through the plan.
  RateLog cut = without_true_rate(log);
  for (auto& c : cut.columns) c.resize(c.size() / 2);
  test::expect_error([&] { segment(cut, &plan); }, {"cal.csv", "shorter than the plan"});
  // A plateau with too few samples.
  SegmentOptions o;
  o.min_samples = 5000;
  test::expect_error([&] { segment(log, nullptr, o); }, {"cal.csv", "plateau 1", "expected at least 5000"});
  // A plan that is not the one the log was recorded with.
  RateListPlanOptions other;
  other.rates_dps = {33, -77};
  other.timing.hold_s = 500;
  const RatePlan wrong = make_rate_list_plan(other);
  test::expect_error([&] { segment(without_true_rate(log), &wrong); }, {"cal.csv", "cannot place the plan"});
}

void expect_same_tables(const SegmentResult& a, const SegmentResult& b) {
  ASSERT_EQ(a.table.rows.size(), b.table.rows.size());
  for (std::size_t k = 0; k < a.table.rows.size(); ++k) {
    const Plateau& p = a.table.rows[k];
    const Plateau& q = b.table.rows[k];
    EXPECT_EQ(p.axis, q.axis) << k;
    EXPECT_EQ(p.rate_dps, q.rate_dps) << k;
    EXPECT_EQ(p.n, q.n) << k;
    EXPECT_EQ(p.raw_dps, q.raw_dps) << k;  // bit for bit: the same sums in the same order
    EXPECT_EQ(p.raw_sd_dps, q.raw_sd_dps) << k;
    EXPECT_EQ(p.true_dps, q.true_dps) << k;
    EXPECT_EQ(p.t_start_s, q.t_start_s) << k;
    EXPECT_EQ(p.t_end_s, q.t_end_s) << k;
  }
  EXPECT_EQ(a.warnings, b.warnings);
  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.offset_s, b.offset_s);
  EXPECT_EQ(a.clock_scale, b.clock_scale);
}

// By plan timing the plateaus' sums come from the log's block sums and the samples of the blocks
// the windows' edges cut: they are the sums of the windows' samples, counted exactly, to
// rounding, with the saturated samples left out, in memory and streamed from a file.
TEST(Segment, PlanTimingSumsAreThoseOfTheWindowsSamples) {
  SeriesPlanOptions po;
  po.timing.hold_s = 7.3;  // windows that start and end inside the 1024-row blocks, at 500 Hz
  const RatePlan plan = make_series_plan(po);
  const RateLog log = without_true_rate(simulate(plan, with_sample_rate(test::clean_device(), 500)));
  const auto dir = test::temp_dir("segment-sums");
  const std::string path = (dir / "log.csv").string();
  write_log(path, log);
  SegmentOptions o;
  o.full_scale_dps = 70;  // the 75 deg/s plateaus saturate
  for (const SegmentResult& r : {segment(log, &plan, o), segment_file(path, {}, &plan, o)}) {
    ASSERT_EQ(r.method, SegmentMethod::plan_timing);
    ASSERT_GT(r.table.rows.size(), 20u);
    const auto& t = log.t_s();
    for (const Plateau& p : r.table.rows) {
      long double sum[3] = {0, 0, 0};
      std::size_t n = 0;
      std::vector<std::size_t> rows;
      for (std::size_t k = 0; k < t.size(); ++k) {
        if (t[k] < p.t_start_s || t[k] > p.t_end_s) continue;
        const double g[3] = {log.raw_dps(0)[k], log.raw_dps(1)[k], log.raw_dps(2)[k]};
        const double limit = o.full_scale_dps * (1 - 1e-9) - 1e-6;
        if (std::abs(g[0]) >= limit || std::abs(g[1]) >= limit || std::abs(g[2]) >= limit) continue;
        rows.push_back(k);
        for (int i = 0; i < 3; ++i) sum[i] += g[i];
        ++n;
      }
      ASSERT_EQ(p.n, n);
      for (int i = 0; i < 3; ++i) {
        const long double mean = sum[i] / static_cast<long double>(n);
        long double ss = 0;
        for (const std::size_t k : rows) ss += (log.raw_dps(i)[k] - mean) * (log.raw_dps(i)[k] - mean);
        const double sd = static_cast<double>(std::sqrt(ss / static_cast<long double>(n - 1)));
        EXPECT_NEAR(p.raw_dps[i], static_cast<double>(mean), 1e-13 * (1 + std::abs(static_cast<double>(mean))));
        EXPECT_NEAR(p.raw_sd_dps[i], sd, 1e-9 * sd);
      }
    }
  }
}

// Streamed from the file, in blocks of a few MiB, segmentation gives what it gives on the log in
// memory: with true-rate columns and by plan timing, with saturated samples, and the same errors.
TEST(Segment, AFileStreamedInBlocksSegmentsAsTheLogInMemory) {
  SeriesPlanOptions po;
  po.timing.hold_s = 30;
  const RatePlan plan = make_series_plan(po);
  const DeviceProfile d = with_sample_rate(test::clean_device(), 500);  // about a million rows: several blocks
  const RateLog log = simulate(plan, d);
  const auto dir = test::temp_dir("segment-stream");
  const std::string with = (dir / "with.csv").string(), without = (dir / "without.csv").string();
  write_log(with, log);
  write_log(without, without_true_rate(log));
  EXPECT_GT(std::filesystem::file_size(with), std::size_t{8} << 20);
  SegmentOptions o;
  o.full_scale_dps = 70;  // the 75 deg/s plateaus saturate: warnings in both
  for (const std::string& path : {with, without}) {
    std::vector<double> progress;
    LogReadOptions read;
    read.progress = [&](double f) { progress.push_back(f); };
    const SegmentResult streamed = segment_file(path, read, &plan, o);
    const SegmentResult whole = segment(read_log(path), &plan, o);
    expect_same_tables(streamed, whole);
    EXPECT_FALSE(streamed.warnings.empty());
    EXPECT_EQ(streamed.table.source, path);
    ASSERT_FALSE(progress.empty());
    EXPECT_TRUE(std::is_sorted(progress.begin(), progress.end()));
    EXPECT_GT(progress.back(), 0.99);
    EXPECT_LE(progress.back(), 1.0);
  }
  EXPECT_EQ(segment_file(without, {}, &plan, o).method, SegmentMethod::plan_timing);
  // The same errors, naming the file.
  SegmentOptions many;
  many.min_samples = 100000;
  test::expect_error([&] { segment_file(with, {}, nullptr, many); }, {with, "plateau 1", "expected at least 100000"});
  test::expect_error([&] { segment_file(without, {}, nullptr); }, {without, "no true-rate columns"});
  RateListPlanOptions longer;
  longer.rates_dps = {10, 20, 30, 40, 50, 60, 70};
  longer.timing.hold_s = 2000;
  const RatePlan too_long = make_rate_list_plan(longer);
  test::expect_error([&] { segment_file(without, {}, &too_long); }, {without, "cannot place the plan"});
}

}  // namespace
}  // namespace gyrocal
