// The thermal model and its fit (models/thermal.hpp, models/thermal_fit.hpp): the fit recovering
// known coefficients, the degree refusal on two clusters, equal temperature weights, the lag,
// every refusal; compensation with the temp column; the PX4 and ArduPilot parameters parsed back
// and evaluated as the stacks do.
#include <Eigen/LU>
#include <cmath>
#include <map>
#include <sstream>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/evaluate/thermal_check.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/thermal_fit.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/device.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// A series of one-second means whose bias is bias(temp) exactly, over the given temperatures.
template <class Bias>
ThermalSeries synthetic(const std::vector<double>& temps, Bias bias) {
  ThermalSeries s;
  s.source = "synthetic";
  for (std::size_t k = 0; k < temps.size(); ++k) {
    s.t_s.push_back(static_cast<double>(k));
    s.temp_c.push_back(temps[k]);
    const Eigen::Vector3d b = bias(temps[k]);
    for (int i = 0; i < 3; ++i) s.raw_dps[static_cast<std::size_t>(i)].push_back(b[i]);
    s.samples.push_back(100);
    s.total_samples += 100;
    s.min_temp_c = std::min(s.min_temp_c, temps[k]);
    s.max_temp_c = std::max(s.max_temp_c, temps[k]);
  }
  return s;
}

std::vector<double> ramp(double from, double to, std::size_t n) {
  std::vector<double> t(n);
  for (std::size_t k = 0; k < n; ++k) t[k] = from + (to - from) * static_cast<double>(k) / static_cast<double>(n - 1);
  return t;
}

ThermalFitOptions options(int degree, Hysteresis h = Hysteresis::off) {
  ThermalFitOptions o;
  o.degree = degree;
  o.hysteresis = h;
  return o;
}

TEST(ThermalFit, RecoversACubicExactly) {
  const auto bias = [](double t) {
    const double x = t - 20;
    return Eigen::Vector3d(0.5 + 0.02 * x - 3e-4 * x * x + 2e-6 * x * x * x, -0.3 - 0.01 * x, 0.1 + 1e-5 * x * x * x);
  };
  const ThermalFit fit = fit_thermal(synthetic(ramp(-10, 50, 3000), bias), options(3), nullptr);
  const ThermalCorrection& c = fit.model->correction();
  EXPECT_EQ(c.degree(), 3);
  EXPECT_NEAR(c.tmin_c, -10, 1e-12);
  EXPECT_NEAR(c.tmax_c, 50, 1e-12);
  for (double t : {-10.0, 0.0, 17.3, 35.0, 50.0}) EXPECT_LT((c.bias_dps(t) - bias(t)).norm(), 1e-9) << t;
  EXPECT_LT(c.standard_errors_dps.maxCoeff(), 1e-9);  // the curve is the data's, to rounding
  EXPECT_LT(fit.report.compensated.peak_to_peak_dps.maxCoeff(), 1e-9);
  EXPECT_GT(fit.report.raw.peak_to_peak_dps[0], 0.5);
}

TEST(ThermalFit, TwoIsothermalClustersAllowALineOnly) {
  std::vector<double> temps(600, 10.0);
  temps.insert(temps.end(), 600, 30.0);
  for (std::size_t k = 0; k < temps.size(); ++k) temps[k] += 0.05 * std::sin(static_cast<double>(k));  // sensor noise
  const ThermalFit fit = fit_thermal(synthetic(temps, [](double t) { return Eigen::Vector3d(0.01 * t, 0, -0.02 * t); }),
                                     options(3), nullptr);
  EXPECT_EQ(fit.report.distinct_temperatures, 2u);
  EXPECT_EQ(fit.model->correction().degree(), 1);
  ASSERT_EQ(fit.report.warnings.size(), 1u);
  EXPECT_NE(fit.report.warnings[0].find("degree 1 instead of 3"), std::string::npos) << fit.report.warnings[0];
  EXPECT_NEAR(fit.model->correction().coefficients_dps(0, 1), 0.01, 1e-6);
  // --degree auto never goes past what the clusters allow.
  const ThermalFit automatic = fit_thermal(
      synthetic(temps, [](double t) { return Eigen::Vector3d(0.01 * t, 0, -0.02 * t); }), options(-1), nullptr);
  EXPECT_LE(automatic.model->correction().degree(), 1);
}

TEST(ThermalFit, RefusesANarrowSpanAndAcceptsItWhenAsked) {
  const ThermalSeries s = synthetic(ramp(20, 26, 600), [](double t) { return Eigen::Vector3d(0.01 * t, 0, 0); });
  test::expect_error([&] { fit_thermal(s, options(1), nullptr); }, {"span 6.00 deg C", "--min-span-c"});
  ThermalFitOptions o = options(1);
  o.min_span_c = 5;
  EXPECT_NEAR(fit_thermal(s, o, nullptr).model->correction().coefficients_dps(0, 1), 0.01, 1e-9);
  o.bin_c = 0;
  test::expect_error([&] { fit_thermal(s, o, nullptr); }, {"--bin-c"}, ErrorKind::usage);
}

TEST(ThermalFit, EqualTemperatureWeightsKeepTheColdEnd) {
  // A slow hot end: most of the session's time above 40 C. The bias curves, so a cubic fitted to
  // every second alike bends toward the hot end and misses the cold one.
  std::vector<double> temps = ramp(-10, 40, 500);
  const std::vector<double> hot = ramp(40, 60, 20000);
  temps.insert(temps.end(), hot.begin(), hot.end());
  const auto bias = [](double t) { return Eigen::Vector3d::Constant(0.3 * std::expm1((t - 25) / 15)); };
  const ThermalSeries s = synthetic(temps, bias);
  ThermalFitOptions by_time = options(2);
  by_time.equal_temperature_weights = false;
  const ThermalFit equal = fit_thermal(s, options(2), nullptr);
  const ThermalFit timed = fit_thermal(s, by_time, nullptr);
  const double cold = -10;
  const double err_equal = std::abs(equal.model->correction().bias_dps(cold)[0] - bias(cold)[0]);
  const double err_timed = std::abs(timed.model->correction().bias_dps(cold)[0] - bias(cold)[0]);
  EXPECT_LT(2 * err_equal, err_timed) << err_equal << " " << err_timed;
}

// A profile with a pure linear tempco and every noise term off: a chamber ramp of it.
DeviceProfile linear_device(double mems_lag_s) {
  DeviceProfile d = load_device("mpu6050");
  GyroSpec& g = d.gyro;
  g.noise_density_dps_rthz.setZero();
  g.bias_instability_dps.setZero();
  g.rate_random_walk_dps_rts = 0;
  g.bias_curve_dps.setZero();
  g.temp_rise_c = 0;
  g.mems_lag_s = mems_lag_s;
  g.internal_rate_hz = 10;
  g.sample_rate_hz = 10;
  g.lowpass_hz = 0;
  d.table.earth_rate_dph = 0;
  return d;
}

TEST(ThermalFit, RecoversTheLinearTempcoOfASimulatedRampWithinTwoPercent) {
  ThermalPlanOptions p;
  p.from_c = 0;
  p.to_c = 40;
  p.ramp_c_per_min = 2;
  p.soak_min = 5;
  const RateLog log = simulate(make_thermal_plan(p), linear_device(0));
  const ThermalFit fit = fit_thermal(thermal_series(log), options(1), nullptr);
  const Eigen::Vector3d truth = load_device("mpu6050").gyro.bias_tempco_dps_per_c;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(fit.model->correction().coefficients_dps(i, 1) / truth[i], 1.0, 0.02) << i;
}

TEST(ThermalFit, TheLagOfACycleIsFoundAndPaysOff) {
  ThermalPlanOptions p;
  p.from_c = 0;
  p.to_c = 50;
  p.ramp_c_per_min = 2;
  p.soak_min = 10;
  p.cycle = true;
  const RateLog log = simulate(make_thermal_plan(p), linear_device(120));
  const ThermalSeries s = thermal_series(log);
  const ThermalFit fit = fit_thermal(s, options(1, Hysteresis::automatic), nullptr);
  EXPECT_TRUE(fit.report.lag_kept);
  EXPECT_NEAR(fit.model->correction().lag_s, 120, 120 * 0.2);
  EXPECT_LT(fit.report.heldout_lag_dps, 0.5 * fit.report.heldout_no_lag_dps);
  const ThermalFit off = fit_thermal(s, options(1, Hysteresis::off), nullptr);
  EXPECT_EQ(off.model->correction().lag_s, 0);
  EXPECT_LT(2 * fit.report.compensated.peak_to_peak_dps.maxCoeff(), off.report.compensated.peak_to_peak_dps.maxCoeff());
}

TEST(ThermalFit, RefusesALogWithoutTemperatureOrThatTurns) {
  RateLog log;
  log.source = "no-temp.csv";
  for (const char* n : {"t", "gx", "gy", "gz"}) log.add_column(n, {0, 1, 2});
  test::expect_error([&] { thermal_series(log); }, {"no-temp.csv", "no temp column"});
  log.add_column("temp", {20, 21, 22});
  log.add_column("wx", {0, 5, 0});
  log.add_column("wy", {0, 0, 0});
  log.add_column("wz", {0, 0, 0});
  test::expect_error([&] { thermal_series(log); }, {"the table turns here", "static session"});
  log.column("wx") = {0, 0, 0};
  log.column("temp") = {20, 21, 2000};
  test::expect_error([&] { thermal_series(log); }, {"temp is 2000 deg C"});
}

ThermalModel sample_model(double lag_s, std::unique_ptr<Model> base = nullptr) {
  ThermalCorrection c;
  c.tref_c = 25;
  c.tmin_c = -5;
  c.tmax_c = 60;
  c.lag_s = lag_s;
  c.coefficients_dps.resize(3, 4);
  c.coefficients_dps << 0.4, 0.02, 1e-4, 2e-6, -0.2, -0.015, 5e-5, -1e-6, 0.1, 0.01, -2e-5, 3e-7;
  c.standard_errors_dps = Eigen::MatrixXd::Constant(3, 4, 1e-6);
  if (base) c.zero_dps = zero_rate_raw_dps(*base);
  return ThermalModel(std::move(c), std::move(base));
}

TEST(ThermalModel, ReadsBackWhatItWritesAndRefusesDamage) {
  const ThermalModel m = sample_model(
      30, std::make_unique<LinearModel>(Eigen::Vector3d(0.4, -0.2, 0.1), Eigen::Matrix3d::Identity() * 1.01));
  const Json doc = m.to_json();
  const auto back = model_from_json(doc, "t.json");
  ASSERT_NE(back->thermal_correction(), nullptr);
  EXPECT_EQ(back->thermal_correction()->coefficients_dps, m.correction().coefficients_dps);
  EXPECT_EQ(back->thermal_correction()->lag_s, 30);
  EXPECT_EQ(back->thermal_correction()->zero_dps, m.correction().zero_dps);
  EXPECT_EQ(back->to_json(), doc);
  const auto refused = [&](const std::function<void(Json&)>& damage, std::initializer_list<std::string> text) {
    Json bad = doc;
    damage(bad);
    SCOPED_TRACE(*text.begin());
    test::expect_error([&] { model_from_json(bad, "bad.json"); }, text);
  };
  refused([](Json& d) { d["thermal"]["tmax_c"] = -10; }, {"bad.json", "tmax_c", "above tmin_c"});
  refused([](Json& d) { d["thermal"]["degree"] = 9; }, {"degree"});
  refused([](Json& d) { d["thermal"]["degree"] = 2; }, {"coefficients_dps"});
  refused([](Json& d) { d["thermal"]["coefficients_dps"][0][3] = 1e308; }, {"coefficients_dps", "finite"});
  refused([](Json& d) { d["thermal"]["lag_s"] = -1; }, {"lag_s"});
  refused([](Json& d) { d["thermal"]["tref_c"] = 500; }, {"tref_c"});
  refused([](Json& d) { d["base"] = d; }, {"base", "without a thermal part"});
  refused([](Json& d) { d.erase("base"); }, {"zero_dps", "without a \"base\""});
}

TEST(ThermalModel, CompensatesEachRowAtItsTemperatureAndCountsTheClamped) {
  const Eigen::Matrix3d K = (Eigen::Matrix3d() << 1.02, 0.01, 0, -0.01, 0.98, 0.005, 0, 0.003, 1.01).finished();
  const ThermalModel m = sample_model(0, std::make_unique<LinearModel>(Eigen::Vector3d(0.4, -0.2, 0.1), K));
  RateLog log;
  log.source = "warm.csv";
  const std::vector<double> temps = {-20, 0, 25, 40, 60, 70};
  std::vector<double> t, gx, gy, gz;
  for (std::size_t k = 0; k < temps.size(); ++k) {
    t.push_back(static_cast<double>(k));
    gx.push_back(1.0 + static_cast<double>(k));
    gy.push_back(-2.0);
    gz.push_back(0.5 * static_cast<double>(k));
  }
  log.add_column("t", t);
  log.add_column("gx", gx);
  log.add_column("gy", gy);
  log.add_column("gz", gz);
  log.add_column("temp", temps);
  const RateLog out = compensate_log(m, log);
  for (std::size_t k = 0; k < temps.size(); ++k) {
    const Eigen::Vector3d p = m.correction().bias_dps(std::clamp(temps[k], -5.0, 60.0));
    const Eigen::Vector3d want = K.inverse() * (Eigen::Vector3d(gx[k], gy[k], gz[k]) - p);
    EXPECT_LT((Eigen::Vector3d(out.column("gx")[k], out.column("gy")[k], out.column("gz")[k]) - want).norm(), 1e-12);
  }
  // Block by block, the same, and the clamped samples counted: one below, one above.
  double* g[3] = {gx.data(), gy.data(), gz.data()};
  ThermalState state;
  remove_thermal_offset(m.correction(), t.data(), temps.data(), g, 3, state);
  double* g2[3] = {gx.data() + 3, gy.data() + 3, gz.data() + 3};
  remove_thermal_offset(m.correction(), t.data() + 3, temps.data() + 3, g2, 3, state);
  EXPECT_EQ(state.below, 1u);
  EXPECT_EQ(state.above, 1u);
  EXPECT_NE(state.clamp_warning(m.correction(), "warm.csv").find("1 samples below"), std::string::npos);
  // Without temperature: refused.
  RateLog cold = log;
  cold.names.pop_back();
  cold.columns.pop_back();
  test::expect_error([&] { compensate_log(m, cold); }, {"thermal part", "no temp column"});
}

TEST(ThermalModel, TheLagRunsAcrossBlocksAsOverTheWholeLog) {
  const ThermalModel m = sample_model(20);
  std::vector<double> t, temp, g0(400, 0.0), g1(400, 0.0), g2(400, 0.0);
  for (int k = 0; k < 400; ++k) t.push_back(0.1 * k), temp.push_back(10 + 0.05 * k);
  std::vector<double> w0 = g0, w1 = g1, w2 = g2;
  double* whole[3] = {w0.data(), w1.data(), w2.data()};
  ThermalState a;
  remove_thermal_offset(m.correction(), t.data(), temp.data(), whole, 400, a);
  ThermalState b;
  for (std::size_t first = 0; first < 400; first += 130) {
    const std::size_t n = std::min<std::size_t>(130, 400 - first);
    double* part[3] = {g0.data() + first, g1.data() + first, g2.data() + first};
    remove_thermal_offset(m.correction(), t.data() + first, temp.data() + first, part, n, b);
  }
  EXPECT_EQ(g0, w0);
  EXPECT_EQ(g2, w2);
  // The lag: a ramp of r from the first temperature through a lag tau is T0 + r (t - tau (1 - e^(-t/tau)));
  // the discrete lag takes each sample's temperature at once, a step of r dt ahead at most.
  const double end_t = 39.9, r = 0.5, tau = 20;
  const double lagged_end = 10 + r * (end_t - tau * (1 - std::exp(-end_t / tau)));
  EXPECT_NEAR(-w0.back(), m.correction().bias_dps(lagged_end)[0], 0.04 * r * 0.1 * 1.5);
}

// The stack parameter files read back: name -> value.
std::map<std::string, double> read_params(const std::string& text, bool px4) {
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::string name, value;
    if (px4) {
      std::istringstream f(line);
      std::string vehicle, component, type;
      f >> vehicle >> component >> name >> value >> type;
    } else {
      const std::size_t comma = line.find(',');
      name = line.substr(0, comma);
      value = line.substr(comma + 1);
    }
    out[name] = std::stod(value);
  }
  return out;
}

TEST(ThermalExport, Px4AndArduPilotGiveTheModelsBiasAsTheirCodeComputesIt) {
  const ThermalModel m = sample_model(0);
  ExportOptions o;
  o.device_id = 2293768;
  const ParameterFile px4 = export_parameters(m, FlightStack::px4, o, "");
  const ParameterFile ap = export_parameters(m, FlightStack::ardupilot, o, "");
  const auto p = read_params(px4.text, true);
  const auto a = read_params(ap.text, false);
  EXPECT_EQ(p.at("TC_G_ENABLE"), 1);
  EXPECT_EQ(p.at("TC_G0_ID"), 2293768);
  EXPECT_EQ(p.at("CAL_GYRO0_XOFF"), 0);
  EXPECT_EQ(a.at("INS_TCAL1_ENABLE"), 1);
  const double rad = kPi / 180;
  for (double temp : {-30.0, -5.0, 3.3, 25.0, 47.9, 60.0, 90.0}) {
    // PX4: X0 + X1 dT + X2 dT^2 + X3 dT^3, dT = clamp(T, TMIN, TMAX) - TREF.
    const double dt = std::clamp(temp, p.at("TC_G0_TMIN"), p.at("TC_G0_TMAX")) - p.at("TC_G0_TREF");
    // ArduPilot: p(T - Tmid) - p(CALTEMP - Tmid) + INS_GYROFFS, p(x) = (G1 + (G2 + G3 x) x) x 1e-6.
    const double tmin = a.at("INS_TCAL1_TMIN"), tmax = a.at("INS_TCAL1_TMAX"), tmid = 0.5 * (tmin + tmax);
    const double x = std::clamp(temp, tmin, tmax) - tmid;
    const double xc = std::clamp(a.at("INS_GYR1_CALTEMP"), tmin, tmax) - tmid;
    const Eigen::Vector3d want = m.correction().bias_dps(temp) * rad;
    const char* axes[] = {"X", "Y", "Z"};
    for (int i = 0; i < 3; ++i) {
      const auto c = [&](int k) { return p.at("TC_G0_X" + std::to_string(k) + "_" + std::to_string(i)); };
      const double px4_offset = c(0) + c(1) * dt + c(2) * dt * dt + c(3) * dt * dt * dt;
      EXPECT_NEAR(px4_offset, want[i], 2e-7 * std::abs(want[i]) + 1e-9) << temp << " " << i;
      const auto g = [&](int k) { return a.at("INS_TCAL1_GYR" + std::to_string(k) + "_" + axes[i]); };
      const auto poly = [&](double v) { return (g(1) + (g(2) + g(3) * v) * v) * v * 1e-6; };
      const double ap_offset = poly(x) - poly(xc) + a.at(std::string("INS_GYROFFS_") + axes[i]);
      EXPECT_NEAR(ap_offset, want[i], 2e-7 * std::abs(want[i]) + 1e-9) << temp << " " << i;
    }
  }
  // What the stacks cannot hold is said: PX4's 1 deg C steps, a lag.
  const ThermalModel lagged = sample_model(60);
  const ParameterFile lp = export_parameters(lagged, FlightStack::px4, o, "");
  bool lag_said = false, steps_said = false;
  for (const std::string& d : lp.dropped) {
    lag_said |= d.find("60 s lag") != std::string::npos;
    steps_said |= d.find("1 deg C") != std::string::npos;
  }
  EXPECT_TRUE(lag_said && steps_said);
  // PX4 maps TC_G0 to a gyro by its id: refused without one.
  test::expect_error([&] { export_parameters(m, FlightStack::px4, ExportOptions{}, ""); }, {"--device-id"},
                     ErrorKind::usage);
}

TEST(ThermalExport, ArduPilotRefusesARangeWhoseMiddleIsBelowZero) {
  ThermalModel m = sample_model(0);
  ThermalCorrection c = m.correction();
  c.tmin_c = -40;
  c.tmax_c = 20;
  const ThermalModel cold(c, nullptr);
  test::expect_error([&] { export_parameters(cold, FlightStack::ardupilot, ExportOptions{}, ""); },
                     {"middle of TMIN and TMAX", "-10"});
}

TEST(ThermalCheck, ADifferentSessionShowsTheDriftBeforeAndAfter) {
  const auto bias = [](double t) { return Eigen::Vector3d(0.02 * t, -0.01 * t, 0.005 * t); };
  const ThermalFit fit = fit_thermal(synthetic(ramp(0, 40, 2000), bias), options(1), nullptr);
  const ThermalCheck check = check_thermal(synthetic(ramp(5, 45, 1000), bias), *fit.model);
  EXPECT_NEAR(check.raw.peak_to_peak_dps[0], 0.02 * 40, 0.02);
  EXPECT_LT(check.compensated.peak_to_peak_dps[0], 0.02 * 5 + 1e-6);  // beyond 40 C the model holds its end
  EXPECT_GT(check.outside, 0u);
  ASSERT_EQ(check.warnings.size(), 1u);
  const LinearModel plain(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  test::expect_error([&] { check_thermal(synthetic(ramp(0, 40, 100), bias), plain); }, {"no thermal part"},
                     ErrorKind::usage);
}

TEST(ThermalSoaks, RecoverTheScaleTempcoFromFourSoaks) {
  DeviceProfile d = linear_device(0);
  d.table.rate_noise_dps = 0;
  d.gyro.lsb_per_dps = 0;  // no quantisation: the fit's own error, not the output's steps
  SeriesPlanOptions s;
  s.max_dps = 40;
  s.timing.hold_s = 20;
  s.timing.warmup_s = 0;
  const RatePlan plan = with_soaks(make_series_plan(s), {0, 20, 40, 60}, 2, 30);  // 30 min: the board settles
  const auto path = test::temp_dir("soaks") / "soaks.csv";
  write_log(path.string(), simulate(plan, d));
  const PlateauTable means = segment_file(path.string(), LogReadOptions{}, nullptr).table;
  const std::vector<PlateauTemperature> temps = plateau_temperatures(path.string(), {}, means);
  ThermalFitOptions o;
  o.degree = -1;
  const ThermalFit fit = fit_thermal_soaks(means, temps, o);
  ASSERT_EQ(fit.report.soaks.size(), 4u);
  const ThermalCorrection& c = fit.model->correction();
  ASSERT_TRUE(c.has_scale());
  const Eigen::Vector3d ppm = d.gyro.scale_tempco_ppm_per_c;
  const Eigen::Matrix3d k = c.K(c.tref_c);
  for (int i = 0; i < 3; ++i) {
    ASSERT_GE(c.scale_coefficients.cols(), 2);
    EXPECT_NEAR(1e6 * c.scale_coefficients(4 * i, 1) / k(i, i), ppm[i], 5.0) << i;  // the goal: within 50 ppm/C
    EXPECT_NEAR(c.coefficients_dps(i, 1), d.gyro.bias_tempco_dps_per_c[i], 1e-4) << i;
  }
  // The zero-rate rests while the chamber ramps are left out, and said so.
  ASSERT_FALSE(fit.report.warnings.empty());
  EXPECT_NE(fit.report.warnings[0].find("moved more than 2 deg C"), std::string::npos);
  // Compensation at a plateau's temperature: K(T)^-1 (raw - p(T)).
  const Plateau& p = means.rows[means.rows.size() / 2];
  const double t = temps[means.rows.size() / 2].mean_c;
  const Eigen::Vector3d want = c.K(t).inverse() * (p.raw_dps - c.bias_dps(t));
  EXPECT_LT((rate_at_temperature_dps(*fit.model, p.raw_dps, t) - want).norm(), 1e-12);
  // A degree the soaks cannot determine is lowered.
  o.degree = 5;
  const ThermalFit capped = fit_thermal_soaks(means, temps, o);
  EXPECT_EQ(capped.model->correction().degree(), 3);
  // One soak: refused.
  std::vector<PlateauTemperature> one(temps.size(), PlateauTemperature{25, 25, 25});
  test::expect_error([&] { fit_thermal_soaks(means, one, o); }, {"one soak", "plan --temperatures"});
  // The flight stacks take the bias curve and say what K(T) costs; C holds K(T) in every form.
  ExportOptions e;
  e.device_id = 1;
  const ParameterFile px4 = export_parameters(*fit.model, FlightStack::px4, e, "");
  bool said = false;
  for (const std::string& line : px4.dropped) said |= line.find("K(T)") != std::string::npos;
  EXPECT_TRUE(said);
  for (Numeric n : {Numeric::f32, Numeric::f64, Numeric::q31}) {
    ExportOptions c_options;
    c_options.numeric = n;
    c_options.lsb_per_dps = 131;
    const CHeader h = export_c_header(*fit.model, c_options);
    EXPECT_NE(h.text.find("_thermal_scale_coef"), std::string::npos) << to_string(n);
    EXPECT_EQ(h.thermal_vectors, 24u);
    EXPECT_LE(h.thermal_max_error, n == Numeric::q31   ? 1.0
                                   : n == Numeric::f64 ? kF64ToleranceDps
                                                       : 1e-4)
        << to_string(n);
  }
  // q31's scale part solves for rates to 2047 deg/s: a gyro whose int16 full scale is beyond that
  // is refused.
  ExportOptions wide;
  wide.numeric = Numeric::q31;
  wide.lsb_per_dps = 8.2;
  test::expect_error([&] { export_c_header(*fit.model, wide); }, {"2047 deg/s", "f32"});
}

}  // namespace
}  // namespace gyrocal
