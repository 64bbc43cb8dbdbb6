// The turn test: how well a gyro, raw and compensated, integrates a turn of known angle.
//
// Without a rate table, the check of a calibration that anyone can make is a turn through a
// known angle (90 deg against a square edge, 360 deg back to a mark) between two rests. The
// rests are found as in segment/static_detect.hpp; every motion between two rests that turns by
// min_angle_deg or more is a turn. Its angle is integrated by quaternion (exact exponential at
// the log's rate) three ways: the raw gyro; the raw gyro less the mean of the rest before the
// turn (what a bias-only correction gives); and the model's compensated rate. Angles are the
// rotation's angle (0 to 180 deg) and the rate's unwrapped integral along the turn's axis, which
// also counts whole turns. When the log has an accelerometer, the angle between the gravity
// directions of the two rests (calibrated by the model's accelerometer part when it has one) is
// an independent measure of a turn about a horizontal axis.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "gyrocal/core/json_fwd.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/segment/static_detect.hpp"

namespace gyrocal {

struct TurnAngles {
  double rotation_deg = 0;                         // the rotation's angle, 0 to 180
  double unwrapped_deg = 0;                        // integral of the rate along the mean axis, any size, >= 0
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();  // the turn's mean axis (unit)
};

struct TurnCheck {
  std::size_t first = 0, last = 0;  // rows integrated: the last of one rest to the first of the next
  double start_s = 0, end_s = 0;
  TurnAngles raw, rest_bias_removed, compensated;
  double gravity_moved_deg = -1;  // -1 without an accelerometer
};

// A rest of the log, and its gravity magnitude before and after the model's accelerometer part.
struct RestGravity {
  double start_s = 0, end_s = 0;
  double raw_mps2 = 0, calibrated_mps2 = 0;  // |a| and |K_a^-1 (a - b_a)| of the rest's mean (equal without one)
};

struct TurnTest {
  std::vector<TurnCheck> turns;
  std::vector<RestGravity> rests;  // every rest found, when the log has an accelerometer
};

TurnTest check_turns(const RateLog& log,
                     const Model& model,
                     const StaticOptions& options = {},
                     double min_angle_deg = 10);

// The angle a turn is judged by: its unwrapped integral when it or the expected angle is over
// 180 deg, else the rotation's angle.
double judged_angle_deg(const TurnAngles& angles, double expected_deg);

// Text tables of the turns against expected_deg (0: no comparison) and of the rests' gravity.
std::string turns_table(const TurnTest& test, double expected_deg);
// The same as JSON ("format": "gyrocal.turns/1"): per turn its rows, times, and for the raw,
// rest-bias-removed and compensated rates the judged angle, the rotation's angle, the unwrapped
// angle, the axis and (with expected_deg) the error, deg; the gravity moved (null without an
// accelerometer); and every rest's gravity, m/s^2.
Json turns_to_json(const TurnTest& test, double expected_deg);

}  // namespace gyrocal
