// DeviceProfile: the simulated MEMS gyro and the rate table it sits on.
//
// Signal chain of one sensor axis i, evaluated at the internal rate (the chip's 1 kHz gyro rate):
//
//   u        = R_mount (w_table + w_earth)                  sensor-frame input rate, deg/s
//   v_i      = r_i(u_i) * c_i(u_i) * n_i(u_i) * a_i(u_i) * u_i
//              r: low-rate response (0 below threshold_dps, a smooth onset across
//                 threshold_band_dps that wanders with band_gain_sd), c: rate-dependent scale
//                 table, n: 1 + nl2 |u|/FS + nl3 (u/FS)^2, a: 1 +- asymmetry/2 for u >< 0
//   y        = b(T) + (I + tempco (T - T0)) S v + white + bias instability + rate random walk
//              (b(T) and T: GyroSpec's temperature fields)
//   output   = saturate(quantise(lowpass(y))), sampled every internal/output samples
//
// S is the 3x3 scale-factor and cross-axis matrix; the linear part of the whole chain is
// K = S R_mount, which is what the least-squares calibration recovers. Profiles are JSON files
// ("format": "gyrocal.device/1") with units in every field name that carries one (asymmetry,
// band_gain_sd and scale_misalignment are dimensionless); `paper` and `mpu6050` are built
// in (data/devices/).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gyrocal/core/json_fwd.hpp"

namespace gyrocal {

struct AxisResponse {
  double threshold_dps = 0;                            // |u| below this gives no output
  double threshold_band_dps = 0;                       // width of the onset above the threshold
  double band_gain_sd = 0;                             // wander of the gain inside the onset (1 sigma)
  double band_corr_s = 20;                             // correlation time of that wander, s
  double asymmetry = 0;                                // (K+ - K-) / K, fraction
  double nonlinearity_quadratic = 0;                   // nl2: coefficient of |u| / full_scale_dps
  double nonlinearity_cubic = 0;                       // nl3: coefficient of (u / full_scale_dps)^2
  std::vector<std::pair<double, double>> scale_table;  // (input rate deg/s, factor), ascending
};

struct GyroSpec {
  Eigen::Vector3d bias_dps = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scale_misalignment = Eigen::Matrix3d::Identity();  // S, dimensionless
  std::array<AxisResponse, 3> axis{};
  // Per axis (a profile may give one number for all three):
  Eigen::Vector3d noise_density_dps_rthz =
      Eigen::Vector3d::Zero();  // white rate noise N, deg/s/sqrt(Hz): tau-averages have sigma N/sqrt(tau)
  Eigen::Vector3d bias_instability_dps =
      Eigen::Vector3d::Zero();                // flicker bias floor B (Allan minimum ~ 0.664 B), deg/s
  double bias_instability_min_corr_s = 1;     // flicker band, shortest correlation time, s
  double bias_instability_max_corr_s = 3000;  // and longest, s
  double rate_random_walk_dps_rts = 0;        // deg/s/sqrt(s)
  double full_scale_dps = 250;
  double lsb_per_dps = 131;        // quantisation step 1/lsb_per_dps; 0: no quantisation
  double lowpass_hz = 42;          // 2nd-order Butterworth like the DLPF; 0: none
  double internal_rate_hz = 1000;  // the chip's own rate: output samples are every k-th internal one, unfiltered
                                   // beyond lowpass_hz, so noise between sample_rate_hz / 2 and lowpass_hz aliases
  double sample_rate_hz = 100;
  // Temperature. The die warms up from power-on (t + warm-up = 0, where the MEMS element is at
  // the die's temperature): T_die = start_c + rise_c (1 - exp(-(t + warm-up) / time_constant_s)).
  // The MEMS element follows the die through a first-order lag of mems_lag_s (0: none), which
  // makes bias against the reported temperature loop between heating and cooling. With
  // dT = T_mems - start_c, the bias is b + bias_tempco dT + bias_curve expm1(dT / bias_curve_width_c),
  // a smooth curve no polynomial fits exactly, and the scale (1 + scale_tempco 1e-6 dT). The
  // temperature sensor reports T_die + sensor_offset_c, in steps of 1 / sensor_lsb_per_c (0: none).
  double temp_start_c = 25;
  double temp_rise_c = 0;
  double temp_time_constant_s = 600;
  Eigen::Vector3d bias_tempco_dps_per_c = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale_tempco_ppm_per_c = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_curve_dps = Eigen::Vector3d::Zero();
  double bias_curve_width_c = 30;
  double mems_lag_s = 0;
  double temp_sensor_offset_c = 0;
  double temp_sensor_lsb_per_c = 0;
  // g-sensitivity G: output += G f, f the specific force on the sensor axes (hand-held sessions).
  Eigen::Matrix3d g_sensitivity_dps_per_mps2 = Eigen::Matrix3d::Zero();
};

// A low-pass setting of the chip (the MPU-6050's DLPF_CFG): its bandwidth and the internal rate
// it runs at.
struct DlpfMode {
  int mode = 0;
  double lowpass_hz = 0;
  double internal_rate_hz = 1000;
};

// The accelerometer beside the gyro (hand-held sessions): output = b + S f + noise, f the
// specific force (m/s^2) on the sensor axes, filtered like the gyro at its internal rate, then
// quantised and clamped.
struct AccelSpec {
  bool present = false;  // false: the profile has no "accel" section
  Eigen::Vector3d bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scale_misalignment = Eigen::Matrix3d::Identity();  // S, dimensionless
  Eigen::Vector3d noise_density_mps2_rthz = Eigen::Vector3d::Zero();
  double full_scale_g = 2;
  double lsb_per_g = 16384;  // quantisation step g0 / lsb_per_g; 0: no quantisation
  double lowpass_hz = 0;     // 0: the gyro's lowpass_hz
};

struct TableSpec {
  double max_accel_dps2 = 1000;
  double rate_error_ppm = 0;                                         // actual rate = commanded (1 + ppm 1e-6)
  double rate_noise_dps = 0;                                         // rate jitter, 1 sigma at the internal rate
  Eigen::Vector3d mount_misalignment_deg = Eigen::Vector3d::Zero();  // small rotation, table -> sensor
  double earth_rate_dph = 0;                                         // 15.041 for the Earth; 0 to leave it out
  double latitude_deg = 0;
};

struct DeviceProfile {
  std::string name;
  std::string description;
  GyroSpec gyro;
  AccelSpec accel;
  TableSpec table;
  std::vector<DlpfMode> dlpf_modes;  // the chip's filter settings, when the profile lists them

  Eigen::Matrix3d mount_rotation() const;  // R_mount, table frame to sensor frame
  Eigen::Matrix3d linear_K() const;        // S R_mount: what a linear fit should find
};

DeviceProfile profile_from_json(const Json& doc, const std::string& source);
Json to_json(const DeviceProfile& profile);
// A built-in name (paper, mpu6050) or a path to a profile JSON file.
DeviceProfile load_device(const std::string& name_or_path);
// The same device sampled at sample_rate_hz, which must be a whole fraction of its internal rate
// (a usage Error otherwise).
DeviceProfile with_sample_rate(DeviceProfile device, double sample_rate_hz);
std::vector<std::string> builtin_device_names();
// The same device with the chip's filter set to one of its listed modes (--dlpf-mode), or to a
// bandwidth at its own internal rate (--dlpf-hz); usage Errors name what the profile offers.
DeviceProfile with_dlpf_mode(DeviceProfile device, int mode);
DeviceProfile with_lowpass(DeviceProfile device, double lowpass_hz);

}  // namespace gyrocal
