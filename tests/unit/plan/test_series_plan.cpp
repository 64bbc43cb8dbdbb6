#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "gyrocal/core/json.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/plan/series.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

std::vector<double> table1_rates() {
  std::ifstream in(test::source_dir() + "/data/paper/table1_outer_frame_means.csv");
  std::string line;
  std::vector<double> rates;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("rate_dps", 0) == 0) continue;
    rates.push_back(std::stod(line.substr(0, line.find(','))));
  }
  return rates;
}

TEST(Series, R5DecadeIsTheStandardsRoundedValues) {
  EXPECT_EQ(series_decade(Series::R5), (std::vector<double>{1.0, 1.6, 2.5, 4.0, 6.3}));
  EXPECT_EQ(series_decade(Series::R10).size(), 10u);
  EXPECT_EQ(series_decade(Series::R20).size(), 20u);
  EXPECT_EQ(series_decade(Series::R40).size(), 40u);
  for (Series s : {Series::R10, Series::R20, Series::R40}) {
    const auto& v = series_decade(s);
    EXPECT_TRUE(std::is_sorted(v.begin(), v.end()));
    // Every coarser series is contained in the finer ones.
    for (double r5 : series_decade(Series::R5)) EXPECT_NE(std::find(v.begin(), v.end(), r5), v.end());
  }
}

TEST(Series, ValuesAreExactDecimalsCappedByTheMaximum) {
  EXPECT_EQ(series_values(Series::R5, 1, 75), (std::vector<double>{1, 1.6, 2.5, 4, 6.3, 10, 16, 25, 40, 63, 75}));
  EXPECT_EQ(series_values(Series::R5, 1, 63), (std::vector<double>{1, 1.6, 2.5, 4, 6.3, 10, 16, 25, 40, 63}));
  EXPECT_EQ(series_values(Series::R10, 1, 10), (std::vector<double>{1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10}));
  EXPECT_EQ(series_values(Series::R5, 0.1, 0.5), (std::vector<double>{0.1, 0.16, 0.25, 0.4, 0.5}));
  EXPECT_EQ(parse_series("r20"), Series::R20);
  test::expect_error([] { parse_series("R7"); }, {"R7", "R5, R10, R20 or R40"}, ErrorKind::usage);
}

TEST(Plan, R5To75GivesExactlyThePapersTwentyThreePoints) {
  SeriesPlanOptions o;
  o.max_dps = 75;
  const RatePlan plan = make_series_plan(o);
  ASSERT_EQ(plan.steps.size(), 69u);
  std::vector<double> outer;
  for (const PlanStep& s : plan.steps)
    if (s.frame == Frame::outer) outer.push_back(s.rate_dps);
  ASSERT_EQ(outer.size(), 23u);
  std::vector<double> sorted = outer;
  std::sort(sorted.begin(), sorted.end());
  std::vector<double> expected = table1_rates();
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(sorted, expected);
  // Forward then reverse for each magnitude, zero first.
  EXPECT_EQ(outer[0], 0.0);
  for (std::size_t k = 1; k + 1 < outer.size(); k += 2) {
    EXPECT_GT(outer[k], 0.0);
    EXPECT_EQ(outer[k + 1], -outer[k]);
    if (k > 1) {
      EXPECT_GT(outer[k], outer[k - 2]);
    }
  }
  // Frame by frame: outer, middle, inner.
  EXPECT_EQ(plan.steps[0].frame, Frame::outer);
  EXPECT_EQ(plan.steps[23].frame, Frame::middle);
  EXPECT_EQ(plan.steps[46].frame, Frame::inner);
  for (const PlanStep& s : plan.steps) EXPECT_EQ(s.hold_s, 120.0);
}

TEST(Plan, RateListKeepsTheOrder) {
  RateListPlanOptions o;
  o.rates_dps = {-1, 2, -3, 30, -50, 70};
  o.timing.hold_s = 30;
  const RatePlan plan = make_rate_list_plan(o);
  ASSERT_EQ(plan.steps.size(), 6u);
  EXPECT_EQ(plan.kind, PlanKind::validation);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(plan.steps[k].rate_dps, o.rates_dps[k]);
    EXPECT_EQ(plan.steps[k].frame, Frame::outer);
    EXPECT_EQ(plan.steps[k].hold_s, 30.0);
  }
  // Logged time: holds, ramps at 100 deg/s^2 up and down, 5 s rests.
  EXPECT_DOUBLE_EQ(plan.duration_s(), 6 * 30 + 2 * (1 + 2 + 3 + 30 + 50 + 70) / 100.0 + 6 * 5);
}

TEST(Plan, JsonRoundTripIsExact) {
  SeriesPlanOptions o;
  o.series = Series::R40;
  o.max_dps = 333.3;
  o.timing.hold_s = 12.345678901234567;
  const RatePlan plan = make_series_plan(o);
  const RatePlan back = plan_from_json(parse_json(to_json(plan).dump(2), "mem"), "mem");
  ASSERT_EQ(back.steps.size(), plan.steps.size());
  for (std::size_t k = 0; k < plan.steps.size(); ++k) {
    EXPECT_EQ(back.steps[k].rate_dps, plan.steps[k].rate_dps);
    EXPECT_EQ(back.steps[k].hold_s, plan.steps[k].hold_s);
    EXPECT_EQ(back.steps[k].frame, plan.steps[k].frame);
  }
  EXPECT_EQ(back.series, "R40");
}

TEST(Plan, BadFilesAndSettingsAreRefusedClearly) {
  test::expect_error(
      [] { plan_from_json(parse_json("{\"format\": \"gyrocal.plan/1\",\n \"steps\": [}", "p.json"), "p.json"); },
      {"p.json:2:", "invalid JSON"});
  test::expect_error([] { plan_from_json(parse_json(R"({"format": "gyrocal.model/1"})", "p.json"), "p.json"); },
                     {"p.json", "expected \"gyrocal.plan/1\""});
  test::expect_error(
      [] {
        plan_from_json(parse_json(R"({"format": "gyrocal.plan/1", "accel_dps2": 100,
          "steps": [{"frame": "outer", "rate_dps": 1, "hold_s": 10}, {"frame": "sideways", "rate_dps": 1, "hold_s": 10}]})",
                                  "p.json"),
                       "p.json");
      },
      {"p.json", "steps[1].frame", "outer, middle or inner"});
  test::expect_error(
      [] {
        plan_from_json(parse_json(R"({"format": "gyrocal.plan/1", "accel_dps2": 100,
          "steps": [{"frame": "outer", "rate_dps": "fast", "hold_s": 10}]})",
                                  "p.json"),
                       "p.json");
      },
      {"steps[0].rate_dps", "expected a number"});
  test::expect_error([] { read_plan("/nonexistent/plan.json"); }, {"/nonexistent/plan.json", "cannot open"});
  SeriesPlanOptions o;
  o.max_dps = 0.5;
  test::expect_error([&] { make_series_plan(o); }, {"maximum rate"}, ErrorKind::usage);
  test::expect_error([] { parse_frames("outer,outer"); }, {"twice"}, ErrorKind::usage);
}

TEST(Plan, ThresholdAndResolutionTestsBracketEveryStepWithReferences) {
  SeriesPlanOptions o;
  o.max_dps = 10;
  o.frames = {Frame::inner};
  o.zero_hold_s = 600;
  o.threshold_test = true;
  o.threshold_min_dps = 0.1;
  o.resolution_base_dps = -4;
  o.resolution_min_step_dps = 0.01;
  o.resolution_max_step_dps = 0.1;
  const RatePlan p = make_series_plan(o);
  std::vector<double> rates;
  for (const PlanStep& s : p.steps) rates.push_back(s.rate_dps);
  // R5 below 1: 0.1 .. 0.63 as +v, -v, 0; then the series; then -4, -4 - d, -4, ... for d in R5.
  const std::vector<double> expected = {0,      0.1, -0.1,  0,     0.16,   -0.16, 0,    0.25,  -0.25, 0,      0.4,
                                        -0.4,   0,   0.63,  -0.63, 0,      1,     -1,   1.6,   -1.6,  2.5,    -2.5,
                                        4,      -4,  6.3,   -6.3,  10,     -10,   -4,   -4.01, -4,    -4.016, -4,
                                        -4.025, -4,  -4.04, -4,    -4.063, -4,    -4.1, -4};
  EXPECT_EQ(rates, expected);
  EXPECT_EQ(p.steps.front().hold_s, 600);
  EXPECT_EQ(p.steps[1].hold_s, o.timing.hold_s);
  o.threshold_min_dps = 1;
  test::expect_error([&] { make_series_plan(o); }, {"threshold"}, ErrorKind::usage);
  o.threshold_min_dps = 0.1;
  o.resolution_min_step_dps = 0;
  test::expect_error([&] { make_series_plan(o); }, {"resolution"}, ErrorKind::usage);
}

}  // namespace
}  // namespace gyrocal
