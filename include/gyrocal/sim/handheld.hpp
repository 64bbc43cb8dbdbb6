// The simulator of a hand-held session: a procedure (plan/procedure.hpp) carried out by a person
// on a gyro and accelerometer, with no rate table.
//
// The sensor's orientation is a unit quaternion q (sensor to world, world z up), advanced at the
// chip's internal rate by the exact exponential of the body rate. Every pose is reached a few
// degrees off the planned one (pose_error_deg, 1 sigma about each horizontal axis) and at a random
// heading. Moves follow a minimum-jerk angle profile about the axis of the rotation between the
// poses, turns the same about the vertical; the rate is warped by up to +-rate_variation, and a
// wobble of about wobble_deg on a random axis rides on both (zero at their ends). The sensor turns
// about its own centre, so the specific force is gravity alone: f = g q^-1 [0 0 1].
//
//   gyro   the device's signal chain (device.hpp) fed with the body rate plus the Earth's rate
//          (table.earth_rate_dph at table.latitude_deg), plus G f (g-sensitivity);
//   accel  b + S f + white noise, through the same low-pass filter, quantised to g0 / lsb_per_g
//          and clamped at full_scale_g.
//
// The log has t, gx, gy, gz (deg/s), ax, ay, az (m/s^2) and temp (deg C); the same procedure,
// device and seed give the same log, bit for bit.
#pragma once

#include <cstdint>

#include "gyrocal/log/log.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/sim/device.hpp"

namespace gyrocal {

struct HandheldOptions {
  std::uint64_t seed = 1;
  double pose_error_deg = 2;    // tilt of each pose off the planned one, 1 sigma per horizontal axis
  double wobble_deg = 1;        // the hand's wobble during moves and turns
  double rate_variation = 0.2;  // the rate profile is warped by up to this fraction
  double gravity_mps2 = 9.80665;
  void validate() const;  // a usage Error naming the first setting out of range
};

RateLog simulate_handheld(const Procedure& procedure, const DeviceProfile& device, const HandheldOptions& options = {});

}  // namespace gyrocal
