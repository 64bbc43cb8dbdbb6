#include "gyrocal/sim/handheld.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/rotation.hpp"
#include "gyrocal/core/units.hpp"

#include "gyro_chain.hpp"

namespace gyrocal {

namespace {

using Quat = Eigen::Quaterniond;

// Minimum-jerk profile s^3 (10 - 15 s + 6 s^2) from 0 to 1: its derivative, for s in [0, 1].
double min_jerk_rate(double s) { return 30 * s * s * (1 - s) * (1 - s); }

// One hand motion. Its attitude is R(s) = R0 Exp(a theta(s)) Exp(c w(s)) for a move (a fixed body
// axis) and R(s) = Rz(theta(s)) R0 Exp(c w(s)) for a turn about the vertical, s = t / duration:
// theta follows a minimum-jerk profile through a warped time, and the wobble w(s) on the axis c
// vanishes at both ends, so that the motion ends exactly where it was aimed.
struct Motion {
  double duration_s = 0;
  double warp = 0;                                       // rate-profile warp, fraction
  Eigen::Vector3d axis_body = Eigen::Vector3d::UnitZ();  // move: the body axis; turn: the vertical at the start
  double angle_rad = 0;
  Eigen::Vector3d wobble_axis = Eigen::Vector3d::UnitX();  // c, in the body frame at the wobble's root
  double wobble_rad = 0;
  int wobble_cycles = 1;

  // Body rate (rad/s) at time t: Exp(-c w) a theta' + c w'.
  Eigen::Vector3d rate(double t) const {
    const double s = std::clamp(t / duration_s, 0.0, 1.0);
    // Warped time: s' = s + warp sin(2 pi s) / (2 pi), monotone for |warp| < 1.
    const double sw = s + warp * std::sin(2 * kPi * s) / (2 * kPi);
    const double dsw = 1 + warp * std::cos(2 * kPi * s);
    const double theta_rate = angle_rad * min_jerk_rate(sw) * dsw / duration_s;
    const double n = wobble_cycles;
    const double w = wobble_rad * std::sin(kPi * s) * std::sin(2 * kPi * n * s);
    const double w_rate =
        wobble_rad * kPi *
        (std::cos(kPi * s) * std::sin(2 * kPi * n * s) + 2 * n * std::sin(kPi * s) * std::cos(2 * kPi * n * s)) /
        duration_s;
    const Eigen::Vector3d a = Eigen::AngleAxisd(-w, wobble_axis) * axis_body;
    return a * theta_rate + wobble_axis * w_rate;
  }
};

// 2nd-order Butterworth low-pass per axis (the accelerometer's copy of the gyro's filter).
struct Lowpass3 {
  std::array<sim_internal::Biquad, 3> f{};
  bool on = false, first = true;
  Lowpass3(double cutoff_hz, double rate_hz) : on(cutoff_hz > 0) {
    if (on)
      for (auto& b : f) b = sim_internal::Biquad(cutoff_hz, rate_hz);
  }
  Eigen::Vector3d operator()(const Eigen::Vector3d& clean, const Eigen::Vector3d& noisy) {
    if (!on) return noisy;
    if (first) {
      for (int i = 0; i < 3; ++i) f[static_cast<std::size_t>(i)].settle(clean[i]);
      first = false;
    }
    Eigen::Vector3d y;
    for (int i = 0; i < 3; ++i) y[i] = f[static_cast<std::size_t>(i)](noisy[i]);
    return y;
  }
};

Eigen::Vector3d random_unit(Rng& rng) {
  Eigen::Vector3d v(rng.normal(), rng.normal(), rng.normal());
  return v.normalized();
}

// An orientation with body direction `up` pointing up (world z), at heading `yaw`, tilted off it
// by the pose error.
Quat pose_orientation(const Eigen::Vector3d& up, double yaw_rad, double tilt_sd_rad, Rng& rng) {
  const Quat level = Quat::FromTwoVectors(up.normalized(), Eigen::Vector3d::UnitZ());
  const Quat heading(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d tilt(tilt_sd_rad * rng.normal(), tilt_sd_rad * rng.normal(), 0);
  return (rotation_exp(tilt) * heading * level).normalized();
}

}  // namespace

void HandheldOptions::validate() const {
  if (!(pose_error_deg >= 0 && pose_error_deg <= 30)) throw_usage("--pose-error-deg: expected 0 to 30 deg");
  if (!(wobble_deg >= 0 && wobble_deg <= 30)) throw_usage("--wobble-deg: expected 0 to 30 deg");
  if (!(rate_variation >= 0 && rate_variation < 0.9)) throw_usage("--rate-variation: expected 0 up to 0.9");
  if (!(gravity_mps2 > 9.7 && gravity_mps2 < 9.9))
    throw_usage(fmt::format("the simulated gravity must be Earth's, 9.7 to 9.9 m/s^2, not {:g}", gravity_mps2));
}

RateLog simulate_handheld(const Procedure& proc, const DeviceProfile& device, const HandheldOptions& options) {
  const GyroSpec& g = device.gyro;
  const AccelSpec& a = device.accel;
  if (!a.present)
    throw_usage(fmt::format("device '{}' has no accelerometer (\"accel\" section): a hand-held session needs one",
                            device.name));
  if (proc.steps.empty() || proc.steps.front().kind != StepKind::rest)
    throw_usage("the procedure must start with a rest");
  options.validate();

  const double fs = g.sample_rate_hz;
  const std::size_t per_output = static_cast<std::size_t>(std::llround(g.internal_rate_hz / fs));
  const double dt = 1.0 / g.internal_rate_hz;
  const double rows_f = std::floor(proc.duration_s() * fs + 1e-9);
  if (!(rows_f >= 1 && rows_f <= 1e10)) throw Error("the procedure is too long or too short to simulate");
  const std::size_t rows = static_cast<std::size_t>(rows_f);

  RateLog log;
  log.source = "hand-held simulation";
  for (const char* name : {"t", "gx", "gy", "gz", "ax", "ay", "az", "temp"}) {
    log.add_column(name);
    log.columns.back().resize(rows);
  }

  sim_internal::GyroChain gyro(g, options.seed, 0.0);
  Rng hand(options.seed, Stream::sim_hand);
  Rng accel_noise(options.seed, Stream::sim_accel);
  Lowpass3 accel_lpf(a.lowpass_hz > 0 ? a.lowpass_hz : g.lowpass_hz, g.internal_rate_hz);
  const Eigen::Vector3d accel_white_sd = a.noise_density_mps2_rthz * std::sqrt(g.internal_rate_hz);
  const double accel_step = a.lsb_per_g > 0 ? kStandardGravity / a.lsb_per_g : 0.0;
  const double accel_fs = a.full_scale_g * kStandardGravity;

  const double lat = device.table.latitude_deg * kDegToRad;
  const Eigen::Vector3d earth_world_dps =  // world x north, z up
      device.table.earth_rate_dph / kDphPerDps * Eigen::Vector3d(std::cos(lat), 0, std::sin(lat));
  const double tilt_sd = options.pose_error_deg * kDegToRad;

  // The plan's steps as a timeline of motions.
  Quat q = pose_orientation(proc.steps.front().up, 2 * kPi * hand.uniform(), tilt_sd, hand);
  std::size_t step = 0;
  double step_start = 0;
  Motion motion;
  bool moving = false;
  auto start_step = [&](std::size_t k) {
    const ProcedureStep& st = proc.steps[k];
    moving = st.kind != StepKind::rest;
    if (!moving) return;
    motion = Motion{};
    motion.duration_s = st.duration_s;
    motion.warp = options.rate_variation * (2 * hand.uniform() - 1);
    motion.wobble_axis = random_unit(hand);
    motion.wobble_rad = options.wobble_deg * kDegToRad * (0.5 + hand.uniform());
    motion.wobble_cycles = 1 + static_cast<int>(hand.uniform() * 2);
    if (st.kind == StepKind::turn) {
      motion.axis_body = q.conjugate() * Eigen::Vector3d::UnitZ();
      motion.angle_rad = st.angle_deg * kDegToRad;
    } else {
      // To the next rest's pose, at a new heading.
      std::size_t next = k + 1;
      while (next < proc.steps.size() && proc.steps[next].kind != StepKind::rest) ++next;
      const Eigen::Vector3d up = next < proc.steps.size() ? proc.steps[next].up : Eigen::Vector3d::UnitZ();
      // Keep the heading roughly (a person turns the sensor over, not around).
      const double yaw = 0.6 * (2 * hand.uniform() - 1);
      const Quat target = pose_orientation(up, yaw, tilt_sd, hand);
      const Quat delta = (q.conjugate() * target).normalized();  // body frame
      const Eigen::AngleAxisd aa(delta);
      motion.axis_body = aa.axis();
      motion.angle_rad = aa.angle();
    }
  };
  start_step(0);

  const std::size_t total = rows * per_output;
  Eigen::Vector3d y_gyro = Eigen::Vector3d::Zero(), y_accel = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < total; ++j) {
    const double tj = static_cast<double>(j) * dt;
    while (step + 1 < proc.steps.size() && tj >= step_start + proc.steps[step].duration_s) {
      step_start += proc.steps[step].duration_s;
      ++step;
      start_step(step);
    }
    const std::size_t out = j / per_output;
    const bool sample_now = j % per_output == 0;
    if (sample_now) gyro.begin_output(out);

    // Body rate over this internal step (at its midpoint), and the attitude it leads to.
    Eigen::Vector3d w_rad = Eigen::Vector3d::Zero();
    const Eigen::Vector3d up_body = q.conjugate() * Eigen::Vector3d::UnitZ();
    if (moving) w_rad = motion.rate(tj + 0.5 * dt - step_start);
    const Eigen::Vector3d f = options.gravity_mps2 * up_body;  // specific force: gravity's reaction
    const Eigen::Vector3d u_dps = w_rad / kDegToRad + q.conjugate() * earth_world_dps;
    y_gyro = gyro.internal(u_dps, g.g_sensitivity_dps_per_mps2 * f);
    const Eigen::Vector3d clean = a.bias_mps2 + a.scale_misalignment * f;
    Eigen::Vector3d noisy = clean;
    for (int i = 0; i < 3; ++i) noisy[i] += accel_white_sd[i] * accel_noise.normal();
    y_accel = accel_lpf(clean, noisy);
    q = (q * rotation_exp(w_rad * dt)).normalized();

    if (sample_now) {
      log.columns[0][out] = static_cast<double>(out) / fs;
      for (std::size_t i = 0; i < 3; ++i) {
        log.columns[1 + i][out] = gyro.output(y_gyro[static_cast<Eigen::Index>(i)]);
        double v = std::clamp(y_accel[static_cast<Eigen::Index>(i)], -accel_fs, accel_fs);
        if (accel_step > 0) v = std::round(v / accel_step) * accel_step;
        v = std::round(v * 1e6) / 1e6;
        log.columns[4 + i][out] = v == 0.0 ? 0.0 : v;
      }
      log.columns[7][out] = std::round(gyro.temp_c() * 1e4) / 1e4;
    }
  }
  return log;
}

}  // namespace gyrocal
