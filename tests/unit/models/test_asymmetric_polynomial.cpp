#include <cmath>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/models/asymmetric.hpp"
#include "gyrocal/models/polynomial.hpp"
#include "gyrocal/models/table.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

PlateauTable simulated_means(const DeviceProfile& d, double max_dps) { return test::simulated_means(d, max_dps, 3); }

TEST(LinearAsym, RecoversScaleFactorAsymmetry) {
  DeviceProfile d = test::clean_device();
  const Eigen::Vector3d asym(0.01, -0.006, 0.004);
  for (int i = 0; i < 3; ++i) d.gyro.axis[static_cast<std::size_t>(i)].asymmetry = asym[i];
  const AsymmetricLinearModel m = fit_linear_asym(simulated_means(d, 75));
  // The device's positive and negative scale factors are S_ii (1 +- a_i / 2). Tolerance: the noise
  // gives about 1e-5 (as in the linear test); the cross-axis terms of an asymmetric axis
  // (S_ij a_j / 2, at most 6e-5 here) are fitted by one symmetric K_ij and leak a little.
  for (int i = 0; i < 3; ++i) {
    const double S = d.gyro.scale_misalignment(i, i);
    EXPECT_NEAR(m.scale_pos()[i], S * (1 + asym[i] / 2), 1e-4) << i;
    EXPECT_NEAR(m.scale_neg()[i], S * (1 - asym[i] / 2), 1e-4) << i;
  }
  // Compensation inverts the forward model, whatever the signs.
  Rng rng(2, Stream::user);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d w(150 * (rng.uniform() - 0.5), 150 * (rng.uniform() - 0.5), 150 * (rng.uniform() - 0.5));
    EXPECT_LT((m.rate_dps(m.output_dps(w)) - w).norm(), 1e-9);
  }
}

TEST(Poly, RecoversCubicNonlinearity) {
  DeviceProfile d = test::clean_device();
  for (auto& a : d.gyro.axis) a.nonlinearity_cubic = 0.005;  // the datasheet's 0.2 % of full scale
  const PolynomialModel m = fit_poly(simulated_means(d, 200), 3);
  // On axis i the device adds S_ii c3 w (w / FS)^2 = S_ii c3 W^3 / FS^2 u^3 with u = w / W, W = 200.
  // Cross-axis cubic terms (S_ij times that, ~1 %) are not in the model; allow 0.01 deg/s.
  const Json j = m.to_json();
  for (int i = 0; i < 3; ++i) {
    const double expected = d.gyro.scale_misalignment(i, i) * 0.005 * std::pow(200.0, 3) / std::pow(250.0, 2);
    EXPECT_NEAR(j["odd_coefficients_dps"][static_cast<std::size_t>(i)][0].get<double>(), expected, 0.01) << i;
    EXPECT_LT(m.residual_rms_dps[i], 0.01);
  }
  Rng rng(3, Stream::user);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d w(400 * (rng.uniform() - 0.5), 400 * (rng.uniform() - 0.5), 400 * (rng.uniform() - 0.5));
    EXPECT_LT((m.rate_dps(m.output_dps(w)) - w).norm(), 1e-8);
  }
}

TEST(LinearVariants, FilesReadBackExactlyAndBadInputIsRefused) {
  const PlateauTable means = simulated_means(load_device("mpu6050"), 75);
  const auto dir = test::temp_dir("variants");
  for (const char* name : {"linear-asym", "poly"}) {
    const auto model = find_model_type(name).fit(FitData{means, nullptr, {}},
                                                 name == std::string("poly") ? Json{{"degree", 5}} : Json());
    const std::string path = (dir / (std::string(name) + ".json")).string();
    save_model(path, *model);
    const auto back = load_model(path);
    EXPECT_EQ(back->to_json(), model->to_json()) << name;
    const Eigen::Vector3d raw(30.5, -2, 7);
    EXPECT_EQ(back->rate_dps(raw), model->rate_dps(raw)) << name;
  }
  EXPECT_EQ(fit_poly(means, 5).parameter_count(), 18u);
  test::expect_error([&] { fit_poly(means, 4); }, {"odd degree"}, ErrorKind::usage);
  PlateauTable forward_only = means;
  forward_only.source = "fwd.csv";
  std::erase_if(forward_only.rows, [](const Plateau& p) { return p.true_dps[0] < 0; });
  test::expect_error([&] { fit_linear_asym(forward_only); }, {"fwd.csv", "x axis backwards"});
  Json bad = fit_poly(means, 3).to_json();
  bad["degree"] = 5;
  test::expect_error([&] { model_from_json(bad, "p.json"); },
                     {"p.json", "odd_coefficients_dps", "3 rows of 2 numbers"});
}

}  // namespace
}  // namespace gyrocal

namespace gyrocal {
namespace {

TEST(Table, InvertsTheCalibrationCurveAndMapsTheBlindZoneToZero) {
  DeviceProfile d = test::clean_device();
  for (auto& a : d.gyro.axis) {
    a.threshold_dps = 1.2;
    a.nonlinearity_cubic = 0.005;
  }
  const PlateauTable means = simulated_means(d, 75);
  const TableModel m = fit_table(means);
  for (int i = 0; i < 3; ++i) {
    const AxisTable& t = m.axis(i);
    EXPECT_EQ(t.blind_high_dps, 1.0) << i;  // R5: 1.0 is blind, 1.6 is sensed
    EXPECT_EQ(t.blind_low_dps, -1.0) << i;
    EXPECT_GT(t.blind_band_dps, 0.0);
    for (std::size_t k = 1; k < t.output_dps.size(); ++k) EXPECT_GT(t.output_dps[k], t.output_dps[k - 1]);
  }
  // Every sensed calibration plateau maps back to its own rate (knots are exact; the cross-axis
  // iteration converges far below the noise); blind ones map to zero.
  for (const Plateau& p : means.rows) {
    const Eigen::Vector3d w = m.rate_dps(p.raw_dps);
    const double expected = std::abs(p.rate_dps) <= 1.0 ? 0.0 : p.rate_dps;
    EXPECT_NEAR(w[p.axis], expected, 1e-6) << p.rate_dps << " axis " << p.axis;
    // The blind flag is set exactly on the axis whose plateau lies in the blind zone.
    const unsigned flags = m.blind_axes(p.raw_dps);
    const bool in_zone = std::abs(p.rate_dps) <= 1.0 && p.rate_dps != 0;
    if (in_zone) {
      EXPECT_TRUE(flags & (1u << p.axis)) << p.rate_dps << " axis " << p.axis;
    }
    if (std::abs(p.rate_dps) > 1.0) {
      EXPECT_FALSE(flags & (1u << p.axis)) << p.rate_dps << " axis " << p.axis;
    }
  }
  EXPECT_TRUE(m.reports_blind());
  // compensate adds the flags as columns: a row inside the zone and one outside.
  RateLog log;
  log.add_column("t", {0.0, 1.0});
  log.add_column("gx", {m.axis(0).output_dps[0], 0.0});
  log.add_column("gy", {0.0, 0.0});
  log.add_column("gz", {0.0, 0.0});
  for (const Plateau& p : means.rows)
    if (p.axis == 0 && p.rate_dps == 0) {
      for (int i = 0; i < 3; ++i) log.columns[static_cast<std::size_t>(i + 1)][1] = p.raw_dps[i];
      break;
    }
  const RateLog out = compensate_log(m, log);
  ASSERT_TRUE(out.has("blind_x") && out.has("blind_y") && out.has("blind_z"));
  EXPECT_EQ(out.column("blind_x")[0], 0.0);  // the table's first knot: far outside the zone
  EXPECT_EQ(out.column("blind_x")[1], 1.0);  // the zero-rate output
  EXPECT_EQ(out.column("gx")[1], 0.0);
  const auto back = model_from_json(m.to_json(), "t.json");
  EXPECT_EQ(back->to_json(), m.to_json());
  Json bad = m.to_json();
  bad["axes"][0]["output_dps"][1] = -1e6;
  test::expect_error([&] { model_from_json(bad, "t.json"); }, {"t.json", "axes", "increase in output"});
  PlateauTable no_zero = means;
  no_zero.source = "nz.csv";
  std::erase_if(no_zero.rows, [](const Plateau& p) { return p.rate_dps == 0; });
  test::expect_error([&] { fit_table(no_zero); }, {"nz.csv", "zero-rate plateau"});
}

}  // namespace
}  // namespace gyrocal
