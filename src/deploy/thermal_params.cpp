// A thermal model's bias curve as PX4's and ArduPilot's temperature compensation parameters, and
// what of it they cannot hold (docs/file-formats.md, "Thermal parameters").
//
// The stacks' conventions, from their sources:
// - PX4 (src/modules/temperature_compensation/TemperatureCompensation.cpp, calc_thermal_offsets_3D;
//   src/lib/sensor_calibration/Gyroscope.hpp, Correct()): the gyro is raw - thermal - CAL_GYROn_?OFF
//   (rad/s, sensor frame), thermal_i = X0_i + X1_i dT + X2_i dT^2 + X3_i dT^3 with
//   dT = clamp(T, TMIN, TMAX) - TREF; the offsets are republished when T has moved more than 1 C.
// - ArduPilot (libraries/AP_InertialSensor/AP_InertialSensor_tempcal.cpp, correct_sensor): the gyro
//   is raw - [p(T - Tmid) - p(CALTEMP - Tmid)] - INS_GYROFFS (rad/s), p(x) = (G1 + G2 x + G3 x^2) x
//   1e-6 with G1..G3 the INS_TCALn_GYR1..3 vectors, both temperatures clamped to [TMIN, TMAX],
//   Tmid = (TMIN + TMAX) / 2; no correction at all when Tmid <= 0.
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/models/thermal.hpp"

#include "export_internal.hpp"

namespace gyrocal {

namespace {

// The bias as a cubic in (T - ref) over [tmin, tmax] (deg/s): exact for degree <= 3 (a Taylor
// shift), the least-squares cubic on 201 points otherwise; also its largest departure.
struct Cubic {
  Eigen::Matrix<double, 3, 4> c = Eigen::Matrix<double, 3, 4>::Zero();
  double error_dps = 0;
};

Cubic cubic_about(const ThermalCorrection& tc, double ref) {
  constexpr int kPoints = 201;
  Eigen::MatrixXd A(kPoints, 4), Y(kPoints, 3);
  for (int k = 0; k < kPoints; ++k) {
    const double t = tc.tmin_c + (tc.tmax_c - tc.tmin_c) * k / (kPoints - 1.0);
    const double x = (t - ref) / std::max(1.0, 0.5 * (tc.tmax_c - tc.tmin_c));
    for (int j = 0; j < 4; ++j) A(k, j) = std::pow(x, j);
    Y.row(k) = tc.bias_dps(t).transpose();
  }
  const Eigen::MatrixXd sol = A.colPivHouseholderQr().solve(Y);
  const double half = std::max(1.0, 0.5 * (tc.tmax_c - tc.tmin_c));
  Cubic out;
  for (int j = 0; j < 4; ++j) out.c.col(j) = sol.row(j).transpose() / std::pow(half, j);
  out.error_dps = (A * sol - Y).cwiseAbs().maxCoeff();
  if (tc.degree() <= 3) out.error_dps = 0;  // a cubic holds it: what remains is rounding
  return out;
}

// The largest slope of the bias over the range, deg/s per deg C, any axis.
double max_slope(const ThermalCorrection& tc) {
  double s = 0;
  for (int k = 0; k < 200; ++k) {
    const double a = tc.tmin_c + (tc.tmax_c - tc.tmin_c) * k / 200.0;
    const double b = tc.tmin_c + (tc.tmax_c - tc.tmin_c) * (k + 1) / 200.0;
    s = std::max(s, ((tc.bias_dps(b) - tc.bias_dps(a)) / (b - a)).cwiseAbs().maxCoeff());
  }
  return s;
}

StackParameter integer(const std::string& name, long long value) {
  return {name, static_cast<float>(value), std::to_string(value), true};
}

}  // namespace

void thermal_parameters(const ThermalCorrection& tc,
                        FlightStack stack,
                        const ExportOptions& options,
                        ParameterFile& f) {
  const char* xyz[] = {"X", "Y", "Z"};
  const double rad = kPi / 180.0;
  f.thermal = true;
  if (tc.has_scale()) {
    // K(T): the stack assumes K = I; the rate is off by K(T)^-1 - I of it at worst.
    double worst = 0, at = tc.tmin_c;
    for (int k = 0; k <= 64; ++k) {
      const double t = tc.tmin_c + (tc.tmax_c - tc.tmin_c) * k / 64.0;
      const double e =
          Eigen::JacobiSVD<Eigen::Matrix3d>(tc.K(t).inverse() - Eigen::Matrix3d::Identity()).singularValues()[0];
      if (e > worst) worst = e, at = t;
    }
    f.dropped.push_back(fmt::format(
        "the scale and cross-axis part K(T) (the stack assumes 1 and 0): rates off by up to {:.3g} % of the rate (at "
        "{:.1f} deg C)",
        100 * worst, at));
    f.dropped_percent = std::max(f.dropped_percent, 100 * worst);
  }
  if (tc.lag_s > 0) {
    const double cost = max_slope(tc) * tc.lag_s / 60.0;
    f.dropped.push_back(fmt::format(
        "the temperature's {:.4g} s lag (hysteresis): at a ramp of 1 deg C/min it is worth up to {:.4g} deg/s",
        tc.lag_s, cost));
    f.dropped_max_dps = std::max(f.dropped_max_dps, cost);
  }
  if (stack == FlightStack::px4) {
    if (options.device_id < 0)
      throw_usage(
          "export --format px4 of a thermal model: give --device-id, the gyro's CAL_GYRO0_ID (PX4 applies TC_G0 only "
          "to the gyro whose id it names)");
    const Cubic q = cubic_about(tc, tc.tref_c);
    f.dropped_max_dps = std::max(f.dropped_max_dps, q.error_dps);
    if (q.error_dps > 0)
      f.dropped.push_back(
          fmt::format("the degree-{} curve, held as a cubic: up to {:.4g} deg/s off over {:g} to {:g} C", tc.degree(),
                      q.error_dps, tc.tmin_c, tc.tmax_c));
    f.dropped.push_back(fmt::format(
        "per-sample evaluation: PX4 moves its thermal offset when the temperature has moved more than 1 deg C, up to "
        "{:.4g} deg/s behind the curve",
        max_slope(tc) * 1.0));
    // The thermal offsets replace CAL_GYRO0's: zero, or the bias is taken out twice.
    for (int i = 0; i < 3; ++i)
      f.parameters.push_back(float_parameter(fmt::format("CAL_GYRO0_{}OFF", xyz[i]), 0.0, "rad/s"));
    f.parameters.push_back(integer("TC_G_ENABLE", 1));
    // PX4 keeps device ids as uint32 in an INT32 parameter: the same 32 bits.
    f.parameters.push_back(
        integer("TC_G0_ID", static_cast<std::int32_t>(static_cast<std::uint32_t>(options.device_id))));
    f.parameters.push_back(float_parameter("TC_G0_TREF", tc.tref_c, "deg C"));
    f.parameters.push_back(float_parameter("TC_G0_TMIN", tc.tmin_c, "deg C"));
    f.parameters.push_back(float_parameter("TC_G0_TMAX", tc.tmax_c, "deg C"));
    for (int k = 0; k < 4; ++k)
      for (int i = 0; i < 3; ++i)
        f.parameters.push_back(float_parameter(fmt::format("TC_G0_X{}_{}", k, i), q.c(i, k) * rad, "rad/s"));
    f.offset_rad_s.setZero();
    return;
  }
  const double tmid = 0.5 * (tc.tmin_c + tc.tmax_c);
  if (!(tmid > 0))
    throw Error(fmt::format(
        "ArduPilot skips its temperature correction when the middle of TMIN and TMAX is 0 deg C or below; this "
        "model's is {:g} deg C ({:g} to {:g})",
        tmid, tc.tmin_c, tc.tmax_c));
  if (tc.tmin_c < -70 || tc.tmax_c > 80)
    f.dropped.push_back(fmt::format("TMIN {:g} and TMAX {:g} deg C: ArduPilot documents -70 to 80 deg C for them",
                                    tc.tmin_c, tc.tmax_c));
  const Cubic q = cubic_about(tc, tmid);
  f.dropped_max_dps = std::max(f.dropped_max_dps, q.error_dps);
  if (q.error_dps > 0)
    f.dropped.push_back(fmt::format("the degree-{} curve, held as a cubic: up to {:.4g} deg/s off over {:g} to {:g} C",
                                    tc.degree(), q.error_dps, tc.tmin_c, tc.tmax_c));
  // The whole bias is the stack's to remove (a base model's own offset, z, is what its K part is
  // measured against): the offset at Tmid, taken there (CALTEMP), and the curve less its constant.
  const Eigen::Vector3d offset = q.c.col(0) * rad;
  for (int i = 0; i < 3; ++i)
    f.parameters.push_back(float_parameter(fmt::format("INS_GYROFFS_{}", xyz[i]), offset[i], "rad/s"));
  f.parameters.push_back(float_parameter("INS_GYR1_CALTEMP", tmid, "deg C"));
  f.parameters.push_back(integer("INS_TCAL1_ENABLE", 1));
  f.parameters.push_back(float_parameter("INS_TCAL1_TMIN", tc.tmin_c, "deg C"));
  f.parameters.push_back(float_parameter("INS_TCAL1_TMAX", tc.tmax_c, "deg C"));
  for (int k = 1; k <= 3; ++k)
    for (int i = 0; i < 3; ++i)
      f.parameters.push_back(
          float_parameter(fmt::format("INS_TCAL1_GYR{}_{}", k, xyz[i]), q.c(i, k) * rad * 1e6, "1e-6 rad/s"));
  f.offset_rad_s = offset;
}

}  // namespace gyrocal
