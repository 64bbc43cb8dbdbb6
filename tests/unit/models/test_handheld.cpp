// Hand-held calibration: both fits against a simulated device's known truth (the procedures,
// their simulation, the detector and the solver have their stages' tests).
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
