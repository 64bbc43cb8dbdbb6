#include <cmath>

#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/compare.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

PlateauTable simulated_means(const DeviceProfile& d, double max_dps) { return test::simulated_means(d, max_dps, 5); }

const ModelComparison& find(const Comparison& c, const std::string& name) {
  for (const ModelComparison& m : c.models)
    if (m.model == name) return m;
  throw std::runtime_error("no model " + name);
}

TEST(Bootstrap, MeanAndIntervalResampleWholeGroups) {
  // Two groups: {1, 1} and {3}. Resamples give means 1 (both draws the first), 3 (both the
  // second) or 5/3 and 5/3 over 2+1 values... the interval must lie within [1, 3] and hold the mean.
  const BandSummary b = bootstrap_mean({1, 1, 3}, {0, 0, 1}, 4000, 0.95, 7);
  EXPECT_EQ(b.count, 3u);
  EXPECT_DOUBLE_EQ(b.mean_dps, 5.0 / 3.0);
  EXPECT_DOUBLE_EQ(b.ci_low_dps, 1.0);   // a quarter of the resamples draw the first group twice
  EXPECT_DOUBLE_EQ(b.ci_high_dps, 3.0);  // and a quarter the second twice
  // Equal values give a point interval; one group gives no spread to resample.
  const BandSummary flat = bootstrap_mean({2, 2, 2, 2}, {0, 1, 2, 3}, 1000, 0.9, 1);
  EXPECT_EQ(flat.ci_low_dps, 2.0);
  EXPECT_EQ(flat.ci_high_dps, 2.0);
  // Many equal-sized groups: the 95 % interval of the mean of n uniform values is about
  // mean +- 1.96 sd / sqrt(n); check it within 20 %.
  std::vector<double> v;
  std::vector<std::size_t> g;
  for (std::size_t k = 0; k < 400; ++k) {
    v.push_back(static_cast<double>((k * 7919) % 400) / 400.0);
    g.push_back(k);
  }
  const BandSummary u = bootstrap_mean(v, g, 4000, 0.95, 3);
  const double half = 1.96 * std::sqrt(1.0 / 12.0 / 400.0);
  EXPECT_NEAR(u.ci_high_dps - u.mean_dps, half, 0.2 * half);
  EXPECT_NEAR(u.mean_dps - u.ci_low_dps, half, 0.2 * half);
  EXPECT_TRUE(bootstrap_mean({}, {}, 100, 0.95, 1).count == 0);
}

TEST(Compare, CrossValidationPrefersTheModelOfTheDevice) {
  // A device with cubic nonlinearity: the polynomial model predicts held-out rates better than
  // the linear one, in the high band; every held-out plateau appears once per model.
  DeviceProfile d = test::clean_device();
  for (auto& a : d.gyro.axis) a.nonlinearity_cubic = 0.01;
  const PlateauTable means = simulated_means(d, 200);
  CompareOptions o;
  o.models = {{"linear", Json::object(), ""}, {"poly", {{"degree", 3}}, ""}, {"nn", {{"restarts", 2}}, ""}};
  o.bootstrap_resamples = 500;
  const Comparison c = compare_models(means, o);
  ASSERT_EQ(c.models.size(), 3u);
  std::size_t held = 0;
  for (const Plateau& p : means.rows) held += p.rate_dps != 0;
  const ModelComparison& lin = find(c, "linear");
  const ModelComparison& poly = find(c, "poly(degree=3)");
  const ModelComparison& nn = find(c, "nn(restarts=2)");
  for (const ModelComparison* m : {&lin, &poly, &nn}) {
    EXPECT_EQ(m->held_out.size(), held) << m->model;
    EXPECT_EQ(m->low.count + m->high.count, held) << m->model;
    EXPECT_TRUE(m->failures.empty()) << m->model;
    // Resampling whole folds gives the high band's mean a spread (the folds' errors differ).
    EXPECT_LT(m->high.ci_low_dps, m->high.ci_high_dps) << m->model;
  }
  EXPECT_EQ(lin.parameters, 12u);
  EXPECT_EQ(poly.parameters, 15u);
  EXPECT_EQ(nn.parameters, 38u);
  // Cubic 1 % of full scale (250 deg/s) at 200 deg/s is ~1 deg/s of curvature that the linear
  // model spreads over its residuals; the cubic term removes it down to the noise.
  EXPECT_LT(poly.high.mean_dps, 0.2 * lin.high.mean_dps);
  EXPECT_EQ(c.models.front().model, "poly(degree=3)");
  // Records: one per model and held-out plateau, one summary per model.
  const Json j = comparison_to_json(c);
  ASSERT_EQ(j.size(), 3 * held + 3);
  std::size_t summaries = 0;
  for (const Json& r : j) {
    if (r.contains("summary")) {
      ++summaries;
      EXPECT_TRUE(r.contains("low_band_dps") && r.contains("high_band_dps") && r.contains("parameters"));
    } else {
      EXPECT_TRUE(r.contains("model") && r.contains("axis") && r.contains("rate_dps") && r.contains("abs_error_dps"));
    }
  }
  EXPECT_EQ(summaries, 3u);
  const std::string table = comparison_table(c);
  EXPECT_NE(table.find("poly(degree=3)"), std::string::npos);
}

TEST(Compare, AModelThatCannotBeFittedInAFoldIsRankedLastWithTheReason) {
  PlateauTable means = simulated_means(test::clean_device(), 2.5);  // R5 to 2.5: 1, 1.6, 2.5
  CompareOptions o;
  o.models = {{"poly", {{"degree", 7}}, ""}, {"linear", Json::object(), ""}};
  o.bootstrap_resamples = 100;
  const Comparison c = compare_models(means, o);
  EXPECT_EQ(c.models.front().model, "linear");
  EXPECT_FALSE(c.models.back().failures.empty());
  EXPECT_NE(comparison_table(c).find("could not be fitted"), std::string::npos);
  // Bad settings are the user's mistake, reported once, not a failed fold.
  o.models = {{"linear", {{"degree", 3}}, ""}};
  test::expect_error([&] { compare_models(means, o); }, {"takes no settings"}, ErrorKind::usage);
  o.models = {{"nope", Json::object(), ""}};
  test::expect_error([&] { compare_models(means, o); }, {"unknown model 'nope'"}, ErrorKind::usage);
  means.rows.resize(3);
  means.source = "few.csv";
  o.models = {};
  test::expect_error([&] { compare_models(means, o); }, {"few.csv", "two or more"});
}

TEST(Compare, RanksPerBandAndScoresOnlySensedRatesWhenAsked) {
  // A gyro blind below 2 deg/s: no model can recover the 1 and 1.6 deg/s plateaus.
  DeviceProfile d = test::clean_device();
  for (auto& a : d.gyro.axis) a.threshold_dps = 2.0;
  const PlateauTable means = simulated_means(d, 40);
  CompareOptions o;
  o.models = {{"linear", Json::object(), ""}, {"table", Json::object(), ""}};
  o.bootstrap_resamples = 200;
  const Comparison all = compare_models(means, o);
  for (const ModelComparison& m : all.models) {
    EXPECT_GE(m.low_rank, 1);
    EXPECT_GE(m.high_rank, 1);
  }
  // Listed by the high band's rank; each band ranked by its own mean.
  EXPECT_EQ(all.models[0].high_rank, 1);
  EXPECT_LE(all.models[0].high.mean_dps, all.models[1].high.mean_dps);
  const ModelComparison& lo_best = all.models[0].low_rank == 1 ? all.models[0] : all.models[1];
  const ModelComparison& lo_other = all.models[0].low_rank == 1 ? all.models[1] : all.models[0];
  EXPECT_LE(lo_best.low.mean_dps, lo_other.low.mean_dps);
  // metrics finds the threshold on each axis; below it the errors are of the order of the rate.
  const std::array<double, 3> sensed = sensed_from_metrics(means);
  for (double t : sensed) {
    EXPECT_GT(t, 1.6);
    EXPECT_LE(t, 4.0);
  }
  o.sensed_from_dps = sensed;
  const Comparison kept = rescore(all, o);
  ASSERT_EQ(kept.models.size(), 2u);
  for (const ModelComparison& m : kept.models) {
    const ModelComparison& before = find(all, m.model);
    EXPECT_EQ(m.held_out.size(), before.held_out.size());  // the errors are kept, the bands filtered
    EXPECT_LT(m.low.count, before.low.count);
    EXPECT_EQ(m.high.count, before.high.count);
    EXPECT_LT(m.low.mean_dps, 0.5 * before.low.mean_dps);  // the unsensed rates dominated the low band
  }
  // The same as a comparison run with the option from the start.
  const Comparison direct = compare_models(means, o);
  for (std::size_t k = 0; k < direct.models.size(); ++k) {
    EXPECT_EQ(direct.models[k].model, kept.models[k].model);
    EXPECT_EQ(direct.models[k].low.mean_dps, kept.models[k].low.mean_dps);
    EXPECT_EQ(direct.models[k].low_rank, kept.models[k].low_rank);
  }
  const std::string table = comparison_table(kept);
  EXPECT_NE(table.find("Sensed rates only"), std::string::npos);
  const Json j = comparison_to_json(kept);
  for (const Json& r : j)
    if (r.contains("summary")) {
      EXPECT_TRUE(r.contains("low_band_rank") && r.contains("high_band_rank") && r.contains("sensed_from_dps"));
    }
  o.sensed_from_dps = {0, -1, 0};
  test::expect_error([&] { rescore(all, o); }, {"sensed"}, ErrorKind::usage);
}

TEST(Compare, OneThreadOrManyGiveTheSameComparison) {
  const PlateauTable means = simulated_means(test::clean_device(), 40);
  CompareOptions o;
  o.models = comparison_models({"linear", "poly", "table", "nn"}, 3, 2, 9);
  o.bootstrap_resamples = 300;
  o.threads = 1;
  const Json one = comparison_to_json(compare_models(means, o));
  o.threads = 3;
  const Json many = comparison_to_json(compare_models(means, o));
  EXPECT_EQ(one, many);
  EXPECT_EQ(one.dump(), many.dump());
}

}  // namespace
}  // namespace gyrocal
