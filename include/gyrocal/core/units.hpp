// Unit constants. gyrocal works in deg/s, s, deg C and m/s^2; these convert to the units the
// standards and other tools report in.
#pragma once

#include <numbers>

namespace gyrocal {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDegToRad = std::numbers::pi / 180.0;
inline constexpr double kSecondsPerHour = 3600.0;
// deg/h per deg/s (bias, bias instability).
inline constexpr double kDphPerDps = kSecondsPerHour;
// A noise density per sqrt(Hz) as a random walk per sqrt(h) (deg/s/sqrt(Hz) to deg/sqrt(h),
// m/s^2/sqrt(Hz) to m/s/sqrt(h)): sqrt(3600 s/h).
inline constexpr double kRtHzPerRtH = 60.0;
// deg/h/sqrt(h) per deg/s/sqrt(s) (rate random walk): 3600 sqrt(3600).
inline constexpr double kDphRthPerDpsRts = kSecondsPerHour * 60.0;
// deg/h^2 per deg/s^2 (rate ramp).
inline constexpr double kDph2PerDps2 = kSecondsPerHour * kSecondsPerHour;
// Standard gravity, m/s^2 per g (ISO 80000-3).
inline constexpr double kStandardGravity = 9.80665;
// The flicker floor of the Allan deviation per unit bias instability B: sqrt(2 ln 2 / pi)
// (IEEE Std 952, annex C), to the five digits the standard gives.
inline constexpr double kFlickerFloor = 0.66435;

}  // namespace gyrocal
