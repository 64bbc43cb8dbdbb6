// Hand-held calibration: the procedures, their simulation, the static detector, both fits
// against a simulated device's known truth, and the Levenberg-Marquardt solver beneath them.
#include <Eigen/Geometry>
#include <cmath>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <set>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lm.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/rotation.hpp"
#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/evaluate/procedures.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/sim/handheld.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// The MPU-6050 profile with its temperature rise off, so that the truth is one bias and one K.
DeviceProfile steady_mpu6050() {
  DeviceProfile d = load_device("mpu6050");
  d.gyro.temp_rise_c = 0;
  return d;
}

struct Errors {
  double K_max = 0;        // largest |K - K_true| entry
  double b_max_dps = 0;    // largest |b - b_true|
  double Ka_max = 0;       // largest |K_a - K_a_true| entry
  double ba_max_mps2 = 0;  // largest |b_a - b_a_true|
  double Ka_z = 0;         // largest |K_a error| / its standard error
  double K_z = 0;          // largest |K error| / its standard error
};

Errors errors_of(const HandheldFit& fit, const DeviceProfile& d, ProcedureKind kind) {
  const FrameTruth t =
      truth_in_frame(d.gyro.bias_dps, d.gyro.scale_misalignment, d.accel.bias_mps2, d.accel.scale_misalignment, kind);
  const LinearModel& m = fit.model;
  const AccelCorrection& a = *m.accel_correction();
  Errors e;
  e.K_max = (m.K() - t.gyro_K).cwiseAbs().maxCoeff();
  e.b_max_dps = (m.bias_dps() - t.gyro_bias_dps).cwiseAbs().maxCoeff();
  e.Ka_max = (a.K - t.accel_K).cwiseAbs().maxCoeff();
  e.ba_max_mps2 = (a.bias_mps2 - t.accel_bias_mps2).cwiseAbs().maxCoeff();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) e.K_z = std::max(e.K_z, std::abs(m.K()(i, j) - t.gyro_K(i, j)) / m.K_sd(i, j));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j <= i; ++j)
      if (m.handheld.accel_K_sd(i, j) > 0)
        e.Ka_z = std::max(e.Ka_z, std::abs(a.K(i, j) - t.accel_K(i, j)) / m.handheld.accel_K_sd(i, j));
  return e;
}

HandheldFit run(ProcedureKind kind, const DeviceProfile& d, std::uint64_t seed, double pose_error_deg = 2) {
  ProcedureOptions po;
  po.kind = kind;
  const Procedure p = make_procedure(po);
  HandheldOptions ho;
  ho.seed = seed;
  ho.pose_error_deg = pose_error_deg;
  const RateLog log = simulate_handheld(p, d, ho);
  HandheldFitOptions fo;
  fo.procedure = kind;
  return fit_handheld(log, fo);
}

TEST(LevenbergMarquardt, SettingsOutOfRangeAreRefused) {
  const Residuals r = [](const Eigen::VectorXd& p) { return Eigen::VectorXd(p.array() - 1.0); };
  const auto bad = [&](auto change, const char* text) {
    LmOptions o;
    change(o);
    test::expect_error([&] { levenberg_marquardt(r, Eigen::VectorXd::Zero(2), o); }, {text});
  };
  bad([](LmOptions& o) { o.max_iterations = 0; }, "max_iterations");
  bad([](LmOptions& o) { o.relative_tolerance = NAN; }, "tolerances");
  bad([](LmOptions& o) { o.initial_lambda = 0; }, "initial_lambda");
  bad([](LmOptions& o) { o.difference_step = 2; }, "difference_step");
  EXPECT_NEAR(levenberg_marquardt(r, Eigen::VectorXd::Zero(2)).p[0], 1.0, 1e-9);
}

TEST(LevenbergMarquardt, FitsAnExponentialAndGivesItsStandardErrors) {
  // y = 3 exp(-0.7 x) + noise of 0.01: the parameters within a few standard errors.
  Rng rng(5, Stream::user);
  std::vector<double> x, y;
  for (int k = 0; k < 50; ++k) {
    x.push_back(0.1 * k);
    y.push_back(3 * std::exp(-0.7 * x.back()) + 0.01 * rng.normal());
  }
  const Residuals r = [&](const Eigen::VectorXd& p) {
    Eigen::VectorXd out(50);
    for (int k = 0; k < 50; ++k)
      out[k] = p[0] * std::exp(-p[1] * x[static_cast<std::size_t>(k)]) - y[static_cast<std::size_t>(k)];
    return out;
  };
  const LmResult res = levenberg_marquardt(r, Eigen::Vector2d(1, 0.1));
  EXPECT_TRUE(res.converged()) << to_string(res.stop);
  EXPECT_NEAR(res.p[0], 3, 5 * res.standard_error[0]);
  EXPECT_NEAR(res.p[1], 0.7, 5 * res.standard_error[1]);
  EXPECT_GT(res.standard_error[0], 1e-4);
  EXPECT_LT(res.standard_error[0], 0.02);
  EXPECT_LT(res.cost, res.initial_cost / 100);
  // Stopped by its iteration limit: not converged, and it says why.
  LmOptions short_run;
  short_run.max_iterations = 2;
  const LmResult cut = levenberg_marquardt(r, Eigen::Vector2d(1, 0.1), short_run);
  EXPECT_FALSE(cut.converged());
  EXPECT_EQ(cut.stop, LmStop::iteration_limit);
  EXPECT_EQ(to_string(cut.stop), "the iteration limit");
}

TEST(Rotation, IntegratesAConstantRateExactly) {
  std::vector<double> t;
  for (int k = 0; k <= 100; ++k) t.push_back(0.01 * k);
  const Eigen::Vector3d w(30, -20, 60);  // deg/s for 1 s
  const Eigen::Quaterniond q = integrate_rates([&](std::size_t) { return w; }, t, 0, 100);
  EXPECT_NEAR(rotation_angle_deg(q), w.norm(), 1e-9);
  const Eigen::AngleAxisd aa(q);
  EXPECT_NEAR((aa.axis() - w.normalized()).norm(), 0, 1e-9);
}

TEST(Procedure, FerrarisHasSixFacesAndThreeTurnsAndRoundTrips) {
  ProcedureOptions o;
  o.turn_deg = -360;
  const Procedure p = make_procedure(o);
  int turns = 0;
  std::set<std::string> faces;
  for (const ProcedureStep& s : p.steps) {
    if (s.kind == StepKind::turn) {
      ++turns;
      EXPECT_EQ(s.angle_deg, -360);
    }
    if (s.kind == StepKind::rest) faces.insert(s.name);
  }
  EXPECT_EQ(turns, 3);
  EXPECT_EQ(faces, (std::set<std::string>{"x_p", "x_a", "y_p", "y_a", "z_p", "z_a"}));
  const Procedure back = procedure_from_json(to_json(p), "round trip");
  EXPECT_EQ(to_json(back), to_json(p));
  const std::string text = procedure_instructions(p);
  EXPECT_NE(text.find("clockwise"), std::string::npos);
  EXPECT_NE(text.find("right-hand rule"), std::string::npos);
  EXPECT_EQ(face_name(Eigen::Vector3d(0.1, -0.05, -1)), "z_a");
  EXPECT_EQ(face_name(Eigen::Vector3d(1, 1, 0)), "");
}

TEST(Procedure, RefusesWhatNoOneCanDo) {
  ProcedureOptions o;
  o.turn_deg = 10;
  test::expect_error([&] { make_procedure(o); }, {"--turn-deg"}, ErrorKind::usage);
  o = ProcedureOptions{};
  o.kind = ProcedureKind::multi_position;
  o.poses = 2;
  test::expect_error([&] { make_procedure(o); }, {"--poses"}, ErrorKind::usage);
  Json doc = to_json(make_procedure(ProcedureOptions{}));
  doc["steps"][0]["kind"] = "jump";
  test::expect_error([&] { procedure_from_json(doc, "p.json"); }, {"p.json", "steps[0]", "kind"});
}

TEST(Handheld, SimulationIsReproducibleAndHasGravity) {
  const DeviceProfile d = load_device("mpu6050");
  const Procedure p = make_procedure(ProcedureOptions{});
  HandheldOptions o;
  const RateLog a = simulate_handheld(p, d, o), b = simulate_handheld(p, d, o);
  ASSERT_EQ(a.columns, b.columns);
  o.seed = 2;
  const RateLog c = simulate_handheld(p, d, o);
  EXPECT_NE(a.column("gx"), c.column("gx"));
  // At rest the accelerometer reads about g.
  const double n = Eigen::Vector3d(a.column("ax")[0], a.column("ay")[0], a.column("az")[0]).norm();
  EXPECT_NEAR(n, kStandardGravity, 0.8);
  test::expect_error([&] { simulate_handheld(p, load_device("paper"), o); }, {"accelerometer"}, ErrorKind::usage);
}

TEST(Handheld, DetectorFindsEveryRest) {
  const DeviceProfile d = load_device("mpu6050");
  for (ProcedureKind kind : {ProcedureKind::ferraris, ProcedureKind::multi_position}) {
    ProcedureOptions po;
    po.kind = kind;
    const Procedure p = make_procedure(po);
    const RateLog log = simulate_handheld(p, d, HandheldOptions{});
    const StaticDetection det = detect_static(log);
    ASSERT_EQ(det.intervals.size(), p.poses()) << to_string(kind);
    // Every interval lies inside a planned rest.
    double t = 0;
    std::size_t k = 0;
    for (const ProcedureStep& s : p.steps) {
      if (s.kind == StepKind::rest) {
        EXPECT_GE(det.intervals[k].start_s, t - 1e-9);
        EXPECT_LE(det.intervals[k].end_s, t + s.duration_s + 1e-9);
        EXPECT_GT(det.intervals[k].end_s - det.intervals[k].start_s, 0.6 * s.duration_s);
        ++k;
      }
      t += s.duration_s;
    }
  }
}

// The MPU-6050 at its noise (white noise density, quantisation, the Earth's rate) with the parts
// that give a hand-held session no single truth turned off: the temperature rise, the bias
// instability (the bias wanders by some 0.003 deg/s) and the 0.2 % full-scale nonlinearity (the
// K of fast hand motions is then a secant, 0.14 % off). docs/calibrating-without-a-rate-table.md
// gives the figures with them on.
DeviceProfile linear_mpu6050() {
  DeviceProfile d = steady_mpu6050();
  d.gyro.bias_instability_dps.setZero();
  for (AxisResponse& a : d.gyro.axis) {
    a.nonlinearity_cubic = 0;
    a.asymmetry = 0;
  }
  return d;
}

struct Spread {
  Errors worst;
  double K_rms = 0, b_rms_dps = 0;
};

Spread spread_of(ProcedureKind kind, const DeviceProfile& d, double pose_error_deg) {
  Spread s;
  double k2 = 0, b2 = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Errors e = errors_of(run(kind, d, seed, pose_error_deg), d, kind);
    s.worst.K_max = std::max(s.worst.K_max, e.K_max);
    s.worst.b_max_dps = std::max(s.worst.b_max_dps, e.b_max_dps);
    s.worst.Ka_max = std::max(s.worst.Ka_max, e.Ka_max);
    s.worst.ba_max_mps2 = std::max(s.worst.ba_max_mps2, e.ba_max_mps2);
    s.worst.Ka_z = std::max(s.worst.Ka_z, e.Ka_z);
    s.worst.K_z = std::max(s.worst.K_z, e.K_z);
    k2 += e.K_max * e.K_max;
    b2 += e.b_max_dps * e.b_max_dps;
  }
  s.K_rms = std::sqrt(k2 / 20);
  s.b_rms_dps = std::sqrt(b2 / 20);
  fmt::print(
      "{} at {:g} deg pose error, 20 seeds: worst |K - K_true| {:.5f} (RMS {:.5f}), |b - b_true| {:.5f} deg/s "
      "(RMS {:.5f}); accelerometer |K_a - K_a_true| {:.5f}, |b_a - b_a_true| {:.5f} m/s^2\n",
      to_string(kind), pose_error_deg, s.worst.K_max, s.K_rms, s.worst.b_max_dps, s.b_rms_dps, s.worst.Ka_max,
      s.worst.ba_max_mps2);
  return s;
}

// The accelerometer "within its noise": a pose of 3 s averages the MPU-6050's 0.0039 m/s^2/sqrt(Hz)
// to some 0.002 m/s^2, which bounds a bias or a scale error times g.
constexpr double kAccelPoseNoiseMps2 = 0.0039 / 1.7;

TEST(Handheld, MultiPositionRecoversTheDeviceOverTwentySeeds) {
  const Spread s = spread_of(ProcedureKind::multi_position, linear_mpu6050(), 2);
  EXPECT_LT(s.worst.K_max, 1e-3);  // 0.1 %
  EXPECT_LT(s.worst.b_max_dps, 0.01);
  EXPECT_LT(s.worst.ba_max_mps2, 2 * kAccelPoseNoiseMps2);
  EXPECT_LT(s.worst.Ka_max * kStandardGravity, 3 * kAccelPoseNoiseMps2);
  EXPECT_LT(s.worst.Ka_z, 5);  // the standard errors are honest
  EXPECT_LT(s.worst.K_z, 5);
  fmt::print("largest error over its standard error: K {:.2f}, K_a {:.2f}\n", s.worst.K_z, s.worst.Ka_z);
}

TEST(Handheld, FerrarisRecoversTheDeviceOverTwentySeedsOnExactFaces) {
  // Exact faces: what the method assumes. The poses' tilt goes straight into the cross-axis terms.
  const Spread s = spread_of(ProcedureKind::ferraris, linear_mpu6050(), 0);
  EXPECT_LT(s.worst.K_max, 1e-3);
  EXPECT_LT(s.worst.b_max_dps, 0.01);
  EXPECT_LT(s.worst.ba_max_mps2, 2 * kAccelPoseNoiseMps2);
  EXPECT_LT(s.worst.Ka_max * kStandardGravity, 3 * kAccelPoseNoiseMps2);
  const Spread tilted = spread_of(ProcedureKind::ferraris, linear_mpu6050(), 2);
  EXPECT_GT(tilted.worst.Ka_max, 10 * s.worst.Ka_max);
}

// K's standard errors against the seed-to-seed scatter of the Ferraris fit of the hand-held
// profile (poses 2 deg off their faces, every error source of the device on): the error over the
// stated standard error has an RMS near 1, for the scale factors (set by the poses' tilt, to
// second order) and for the cross-axis terms (first order). A propagation of the accelerometer's
// K_a errors into every entry stated the scale factors 10 times too uncertain (RMS z 0.1 to 0.2),
// and warned of an uncertain scale on every session; now only sessions whose poses sat far off
// their faces are warned of (2 of these 20).
TEST(Handheld, FerrarisStandardErrorsMatchTheScatterOverTwentySeeds) {
  const DeviceProfile d = load_device("mpu6050-hand");
  const FrameTruth t = truth_in_frame(d.gyro.bias_dps, d.gyro.scale_misalignment, d.accel.bias_mps2,
                                      d.accel.scale_misalignment, ProcedureKind::ferraris);
  double diag_z2 = 0, cross_z2 = 0;
  int warned = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const HandheldFit f = run(ProcedureKind::ferraris, d, seed);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double z = (f.model.K()(i, j) - t.gyro_K(i, j)) / f.model.K_sd(i, j);
        (i == j ? diag_z2 : cross_z2) += z * z;
      }
    bool any = false;
    for (const std::string& w : f.warnings) any = any || w.find("scale is uncertain") != std::string::npos;
    warned += any ? 1 : 0;
  }
  const double diag_z = std::sqrt(diag_z2 / 60), cross_z = std::sqrt(cross_z2 / 120);
  fmt::print("ferraris, 20 seeds: RMS of error over standard error, scale factors {:.2f}, cross-axis {:.2f}\n", diag_z,
             cross_z);
  EXPECT_GT(diag_z, 0.4);
  EXPECT_LT(diag_z, 2.0);
  EXPECT_GT(cross_z, 0.5);
  EXPECT_LT(cross_z, 2.0);
  EXPECT_LE(warned, 4) << "sessions of 20 warned of an uncertain scale";
}

TEST(Handheld, FitReportsWhatTheSessionCannotDetermine) {
  const DeviceProfile d = linear_mpu6050();
  ProcedureOptions po;
  po.kind = ProcedureKind::multi_position;
  po.poses = 10;
  po.initial_rest_s = 30;
  const RateLog log = simulate_handheld(make_procedure(po), d, HandheldOptions{});
  HandheldFitOptions fo;
  const HandheldFit fit = fit_handheld(log, fo);
  std::string all;
  for (const std::string& w : fit.warnings) all += w + "\n";
  EXPECT_NE(all.find("10 poses after the initial rest; 12 or more are recommended"), std::string::npos) << all;
  EXPECT_NE(all.find("initial rest lasts"), std::string::npos) << all;
  // A Ferraris session without its turns keeps the nominal K and says so.
  ProcedureOptions fer;
  const Procedure p = make_procedure(fer);
  Procedure no_turns = p;
  for (ProcedureStep& s : no_turns.steps)
    if (s.kind == StepKind::turn) s.angle_deg = 0;
  HandheldFitOptions ff;
  ff.procedure = ProcedureKind::ferraris;
  const HandheldFit f2 = fit_handheld(simulate_handheld(no_turns, d, HandheldOptions{}), ff);
  all.clear();
  for (const std::string& w : f2.warnings) all += w + "\n";
  EXPECT_NE(all.find("no turn found for x_rot, y_rot, z_rot"), std::string::npos) << all;
  // A log without the accelerometer is refused, naming what is missing.
  RateLog gyro_only = log;
  for (const char* name : {"ax", "ay", "az"}) {
    const int i = gyro_only.index(name);
    gyro_only.names.erase(gyro_only.names.begin() + i);
    gyro_only.columns.erase(gyro_only.columns.begin() + i);
  }
  test::expect_error([&] { fit_handheld(gyro_only, fo); }, {"ax,ay,az"});
}

// The limits a session is judged by are the fit's options: each is refused out of its range, and
// each is used (a scale warning at a stricter share; a turn that must be nearer --turn-deg).
TEST(Handheld, LimitsAreCheckedAndUsed) {
  const auto refused = [](auto change, const char* name) {
    HandheldFitOptions o;
    change(o.limits);
    test::expect_error([&] { o.validate(); }, {name}, ErrorKind::usage);
  };
  refused([](HandheldLimits& l) { l.scale_warning_fraction = 0; }, "scale_warning_fraction");
  refused([](HandheldLimits& l) { l.up_cosine = 1; }, "up_cosine");
  refused([](HandheldLimits& l) { l.turn_found_fraction = -0.5; }, "turn_found_fraction");
  refused([](HandheldLimits& l) { l.turn_warning_fraction = 2; }, "turn_warning_fraction");
  refused([](HandheldLimits& l) { l.min_rest_samples = 1; }, "min_rest_samples");
  refused([](HandheldLimits& l) { l.max_gravity_fraction = 0.9; }, "max_gravity_fraction");
  refused([](HandheldLimits& l) { l.min_accel_scale = 1.5; }, "min_accel_scale");
  refused([](HandheldLimits& l) { l.g_fit_max_condition = 0.5; }, "g_fit_max_condition");

  ProcedureOptions po;
  po.kind = ProcedureKind::ferraris;
  const RateLog log = simulate_handheld(make_procedure(po), linear_mpu6050(), HandheldOptions{});
  HandheldFitOptions fo;
  fo.procedure = ProcedureKind::ferraris;
  const auto warnings = [&](const HandheldFitOptions& o) {
    std::string all;
    for (const std::string& w : fit_handheld(log, o).warnings) all += w + "\n";
    return all;
  };
  const std::string plain = warnings(fo);
  EXPECT_EQ(plain.find("scale is uncertain"), std::string::npos) << plain;
  HandheldFitOptions strict = fo;
  strict.limits.scale_warning_fraction = 1e-9;
  EXPECT_NE(warnings(strict).find("scale is uncertain"), std::string::npos);
  HandheldFitOptions near = fo;
  near.turn_deg = 330;  // the session turns 360 deg: 8 % off
  EXPECT_EQ(warnings(near).find("far from the 330 deg expected"), std::string::npos);
  near.limits.turn_warning_fraction = 0.05;
  EXPECT_NE(warnings(near).find("far from the 330 deg expected"), std::string::npos);
}

// A 36-pose multi-position session of d (seed 1), fitted with the g-sensitivity.
struct Session {
  RateLog log;
  HandheldFit fit;
};
Session g_sensitivity_session(const DeviceProfile& d) {
  ProcedureOptions po;
  po.kind = ProcedureKind::multi_position;
  Session s{simulate_handheld(make_procedure(po), d, HandheldOptions{}), {}};
  HandheldFitOptions fo;
  fo.g_sensitivity = true;
  s.fit = fit_handheld(s.log, fo);
  return s;
}

TEST(Handheld, RecoversTheGyrosGSensitivity) {
  // The datasheet's 0.1 deg/s/g on every axis, and a cross term: fitted within 5 % of 0.0102.
  DeviceProfile d = linear_mpu6050();
  d.gyro.g_sensitivity_dps_per_mps2 = Eigen::Matrix3d::Identity() * (0.1 / kStandardGravity);
  d.gyro.g_sensitivity_dps_per_mps2(0, 2) = 0.05 / kStandardGravity;
  const Session session = g_sensitivity_session(d);
  const HandheldFit& fit = session.fit;
  const FrameTruth t = truth_in_frame(d.gyro.bias_dps, d.gyro.scale_misalignment, d.accel.bias_mps2,
                                      d.accel.scale_misalignment, ProcedureKind::multi_position);
  const Eigen::Matrix3d& G = fit.model.accel_correction()->g_sensitivity_dps_per_mps2;
  // G acts on the specific force in the calibrated frame: the truth is G_body Q^T, Q the frame's rotation.
  const Eigen::Matrix3d Q = (t.accel_K.inverse() * d.accel.scale_misalignment);
  const Eigen::Matrix3d G_true = d.gyro.g_sensitivity_dps_per_mps2 * Q.transpose();
  EXPECT_LT((G - G_true).cwiseAbs().maxCoeff(), 0.05 * 0.1 / kStandardGravity) << G << "\n" << G_true;
  EXPECT_LT((fit.model.bias_dps() - t.gyro_bias_dps).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_LT((fit.model.K() - t.gyro_K).cwiseAbs().maxCoeff(), 1e-3);
  // Without G in the fit, the bias takes the initial rest's G f: about 0.1 deg/s off on z.
  const HandheldFit plain = fit_handheld(session.log, HandheldFitOptions{});
  EXPECT_GT((plain.model.bias_dps() - t.gyro_bias_dps).cwiseAbs().maxCoeff(), 0.05);
}

TEST(Handheld, CompensateCorrectsTheAccelerometerAndTheModelRoundTrips) {
  const Session session = g_sensitivity_session(linear_mpu6050());
  const RateLog& log = session.log;
  const HandheldFit& fit = session.fit;
  const auto back = model_from_json(fit.model.to_json(), "round trip");
  EXPECT_EQ(back->to_json(), fit.model.to_json());
  ASSERT_TRUE(fit.model.handheld.procedure.has_value());
  // A procedure the program does not know is refused, naming the field, never read as another.
  Json doc = fit.model.to_json();
  doc["fit"]["procedure"] = "multiposition";
  test::expect_error([&] { model_from_json(doc, "m.json"); }, {"m.json", "fit.procedure", "multi-position"});
  ASSERT_NE(back->accel_correction(), nullptr);
  EXPECT_TRUE(back->accel_correction()->has_g_sensitivity);
  // The simulated device has no g-sensitivity: G comes out near zero.
  EXPECT_LT(fit.model.accel_correction()->g_sensitivity_dps_per_mps2.cwiseAbs().maxCoeff(), 2e-3);
  const RateLog out = compensate_log(*back, log);
  // At rest the compensated accelerometer reads g, the compensated gyro about zero.
  const StaticInterval iv = interval_of(out, 100, 4000);
  EXPECT_NEAR(iv.accel_mean_mps2.norm(), kStandardGravity, 0.003);
  EXPECT_LT(iv.gyro_mean_dps.cwiseAbs().maxCoeff(), 0.01);
}

}  // namespace
}  // namespace gyrocal
