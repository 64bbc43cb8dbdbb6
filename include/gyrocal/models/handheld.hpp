// Calibration from a hand-held session: no rate table, gravity and known turns instead.
//
// Both procedures of plan/procedure.hpp give a linear model (output = b + K w, w in the
// calibrated frame) with an accelerometer part (a = b_a + K_a f), and optionally the gyro's
// g-sensitivity G (output += G f), from the static intervals of segment/static_detect.hpp.
//
//   multi-position  (Tedaldi, Pretto, Menegatti 2014) The gyro bias is the mean of the initial
//      rest. The accelerometer's b_a and a lower-triangular K_a (which fixes the calibrated frame:
//      x along the accelerometer's x axis, y in its x-y plane) minimise, by Levenberg-Marquardt,
//      the spread of |K_a^-1 (a_k - b_a)| about g over the poses k. The gyro's K then minimises,
//      again by Levenberg-Marquardt, the difference between the gravity direction measured in each
//      pose and the one predicted by rotating the previous pose's direction through the
//      compensated gyro, integrated by quaternion (exact exponential) at the log's rate.
//   ferraris  (Ferraris, Grimaldi, Parvis 1995) The accelerometer's b_a and full K_a come by
//      least squares from the six faces, taken as +-g along each box axis. The gyro bias is the
//      mean over all rests, and column i of K is the integrated rate of the turn about axis i
//      divided by the turn angle along the measured gravity direction of its pose. K's standard
//      errors hold the gyro's noise over each turn and the poses' tilt off their faces (the spread
//      of K over random tilts of the size the accelerometer's residuals show).
//
// Every parameter gets a standard error: from the Jacobian at the solution and the residual
// variance (Levenberg-Marquardt, least squares), or from the gyro's noise over the integration
// time (the turns). Warnings name what the session cannot determine.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "gyrocal/core/units.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/segment/static_detect.hpp"

namespace gyrocal {

// A hand annotation: name -> [first_row, last_row] (data rows from 0, both ends included).
using Parts = std::vector<std::pair<std::string, std::pair<std::size_t, std::size_t>>>;
// Reads {"x_p": [first, last], ...}; names x_p ... z_a and x_rot ... z_rot (ferraris) or any
// (multi-position poses, none ending in _rot).
Parts read_parts(const std::string& path, ProcedureKind kind);

// What the hand-held fit judges a session by: each limit is a property of a sound session of a
// MEMS IMU, not of one device. The defaults are the tested ones; a change is for study.
struct HandheldLimits {
  // A gyro scale factor uncertain by more than this share (1 sigma) is warned of: a session that
  // improves little on a MEMS gyro's datasheet tolerance (the MPU-6050's +-3 %). A good Ferraris
  // session with poses 2 deg off their faces gives some 0.2 %, a multi-position one 0.02 %.
  double scale_warning_fraction = 0.005;
  // The fewest samples an annotated rest may have (thousands of rests of 2 samples each would
  // otherwise give a calibration).
  std::size_t min_rest_samples = 10;
  // A rest's |a| as a multiple of gravity: outside, the log is not in m/s^2.
  double min_gravity_fraction = 0.3, max_gravity_fraction = 3;
  // The accelerometer's fitted scale factors a real sensor can have.
  double min_accel_scale = 0.5, max_accel_scale = 2;
  // An axis "points up" in a pose when its share of gravity is above this (within 60 deg).
  double up_cosine = 0.5;
  // The largest condition number of the g-sensitivity's least squares, and of the multi-position
  // gyro fit before its poses are warned of as not turning about every axis.
  double g_fit_max_condition = 1e8;
  double gyro_fit_warn_condition = 1e4;
  // Ferraris: a motion between rests on one face counts as that face's turn when it integrates to
  // more than this share of --turn-deg, and is warned of when it is off --turn-deg by more than
  // turn_warning_fraction of it.
  double turn_found_fraction = 0.5;
  double turn_warning_fraction = 0.2;
  // Throws a usage Error naming the limit that is out of its range.
  void validate() const;
};

struct HandheldFitOptions {
  ProcedureKind procedure = ProcedureKind::multi_position;
  double turn_deg = 360;  // ferraris: the turns' angle; the sign found in the data is used
  double gravity_mps2 = kStandardGravity;
  bool g_sensitivity = false;   // fit G too
  double full_scale_dps = 250;  // a motion with a gyro sample at or beyond this is saturated and left out
  StaticOptions detect;
  Parts parts;  // ferraris or multi-position: the hand annotation; empty: automatic
  HandheldLimits limits;
  void validate() const;
};

struct PoseResult {
  std::string name;
  StaticInterval interval;
  double gravity_raw_mps2 = 0;      // |a| of the pose's mean
  double gravity_cal_mps2 = 0;      // |f| after calibration
  double direction_error_deg = -1;  // multi-position: predicted vs measured gravity after the motion into it
};

struct TurnResult {
  std::string name;  // x_rot ...
  int axis = 0;
  std::size_t first = 0, last = 0;  // rows integrated
  double start_s = 0, end_s = 0;    // their times
  double peak_rate_dps = 0;         // the largest raw rate about the axis during the turn
  double raw_angle_deg = 0;         // the raw rate about the axis, bias removed, integrated
  double expected_deg = 0;          // signed; the turn fixes K's column, so the calibrated angle is this
};

struct HandheldFit {
  LinearModel model{Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()};
  ProcedureKind procedure = ProcedureKind::multi_position;
  StaticDetection detection;
  std::vector<PoseResult> poses;
  std::vector<TurnResult> turns;
  std::vector<std::string> warnings;
  double initial_rest_s = 0;
  int accel_iterations = 0, gyro_iterations = 0;
  double gyro_direction_rms_deg = 0;  // multi-position
  std::size_t motions_used = 0;       // multi-position: motions between poses in the gyro fit
};

// detection: the log's static intervals when the caller has found them already (detect_static of
// options.detect), else found here.
HandheldFit fit_handheld(const RateLog& log,
                         const HandheldFitOptions& options,
                         const StaticDetection* detection = nullptr);

}  // namespace gyrocal
