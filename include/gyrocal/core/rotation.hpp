// Attitude from body rates: the rotation a gyro's rates describe over a stretch of samples.
//
// Sample k's rate is held from t[k] to t[k+1] and applied as the exact exponential of its
// rotation vector, q <- q exp(w dt / 2) (quaternion), so that a constant rate about a fixed
// axis integrates without error at any sample rate.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "gyrocal/core/units.hpp"

namespace gyrocal {

// Rotation by the rotation vector v (rad).
inline Eigen::Quaterniond rotation_exp(const Eigen::Vector3d& v) {
  const double a = v.norm();
  if (a < 1e-12) return Eigen::Quaterniond(1, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, v / a));
}

// The rotation from the attitude at t[first] to the attitude at t[last], in the body frame at
// t[first], of the rates rate_dps(k) (deg/s) for k = first ... last - 1.
template <class Rate>
Eigen::Quaterniond integrate_rates(const Rate& rate_dps,
                                   const std::vector<double>& t,
                                   std::size_t first,
                                   std::size_t last) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (std::size_t k = first; k < last; ++k) {
    const Eigen::Vector3d w = rate_dps(k);
    q = q * rotation_exp(w * (kDegToRad * (t[k + 1] - t[k])));
  }
  return q.normalized();
}

// The angle of a rotation, deg, from 0 to 180.
inline double rotation_angle_deg(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond n = q.normalized();
  return 2 * std::atan2(n.vec().norm(), std::abs(n.w())) / kDegToRad;
}

}  // namespace gyrocal
