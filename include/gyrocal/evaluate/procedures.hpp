// Which calibration recovers which parameter: the two hand-held procedures and the rate table,
// on one simulated device over many seeds.
//
// For each seed the device is calibrated three ways: a rate-table series plan (the linear model
// by least squares over plateau means; no accelerometer), a Ferraris session and a
// multi-position session (models/handheld.hpp), each with the defaults a user gets from plan.
// Each result is compared with the device's truth in the frame that calibration defines
// (truth_in_frame; the rate table's is the table's, K = S R_mount). The errors are pooled over
// seeds and axes as RMS values per parameter group. The device is taken without its warm-up's
// temperature rise, which would move the bias and K it is compared with during the long rate-table run.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/sim/device.hpp"

namespace gyrocal {

struct ProcedureComparisonOptions {
  std::size_t seeds = 20;
  double pose_error_deg = 2;  // hand-held poses, 1 sigma per horizontal axis
  double hold_s = 30;         // the rate table's hold at each rate
  std::function<void(double)> progress;
  void validate() const;
};

struct ParameterErrors {
  double gyro_bias_dps = 0;     // RMS of b - b_true
  double gyro_scale = 0;        // RMS of (K_ii - K_ii_true) / K_ii_true
  double gyro_cross = 0;        // RMS of K_ij - K_ij_true, i != j
  double accel_bias_mps2 = -1;  // -1: not calibrated
  double accel_scale = -1;
  double accel_cross = -1;
  double session_s = 0;  // logged time of one calibration
};

struct ProcedureComparison {
  std::string device;
  std::size_t seeds = 0;
  double pose_error_deg = 0;
  ParameterErrors rate_table, ferraris, multi_position;
};

ProcedureComparison compare_procedures(const DeviceProfile& device, const ProcedureComparisonOptions& options);
std::string procedure_comparison_table(const ProcedureComparison& c);  // Markdown

// The true parameters of a simulated device in the frame a procedure calibrates in: the box's
// (ferraris: the sensor axes themselves) or the accelerometer's (multi-position: K_a lower
// triangular, so K_a = L Q with Q a rotation, and the gyro's K seen in that frame is S_g Q^T).
struct FrameTruth {
  Eigen::Vector3d gyro_bias_dps;
  Eigen::Matrix3d gyro_K;
  Eigen::Vector3d accel_bias_mps2;
  Eigen::Matrix3d accel_K;
};
FrameTruth truth_in_frame(const Eigen::Vector3d& gyro_bias_dps,
                          const Eigen::Matrix3d& gyro_S,
                          const Eigen::Vector3d& accel_bias_mps2,
                          const Eigen::Matrix3d& accel_S,
                          ProcedureKind procedure);

}  // namespace gyrocal
