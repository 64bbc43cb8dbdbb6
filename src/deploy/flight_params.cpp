// The parameter files of PX4 and ArduPilot: what of a model the stacks can hold (gyro offsets;
// accelerometer offsets and per-axis scales), and what they drop, measured against the model.
//
// The stacks' conventions, from their sources:
// - PX4 (src/lib/sensor_calibration/Gyroscope.hpp, Accelerometer.hpp, Correct()): the gyro is
//   raw - CAL_GYROn_?OFF (rad/s); the accelerometer (raw - CAL_ACCn_?OFF) * CAL_ACCn_?SCALE (m/s^2),
//   per axis, in the sensor frame before the board rotation.
// - ArduPilot (libraries/AP_InertialSensor/AP_InertialSensor_Backend.cpp,
//   _rotate_and_correct_gyro and _rotate_and_correct_accel): raw - INS_GYROFFS_? (rad/s), and
//   (raw - INS_ACCOFFS_?) * INS_ACCSCAL_? (m/s^2), in the sensor frame; its parameter table
//   documents INS_ACCOFFS_? within +-3.5 m/s^2 and INS_ACCSCAL_? within 0.8 to 1.2.
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/core/version.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/models/thermal.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"

namespace gyrocal {

namespace {

// The widest full scale of common MEMS gyros: an offset beyond it is no gyro's.
constexpr double kMaxOffsetDps = 2000;
// ArduPilot's documented ranges of the accelerometer's parameters.
constexpr double kArduPilotMaxAccelOffsetMps2 = 3.5;
constexpr double kArduPilotMinAccelScale = 0.8, kArduPilotMaxAccelScale = 1.2;

// The raw output at zero rate: the bias for models that have one, otherwise found by Newton's
// method on the model itself.
Eigen::Vector3d zero_rate_output(const Model& model) {
  if (const ExportType& type = export_type_of(model); type.zero_rate_output) return type.zero_rate_output(model);
  if (const std::optional<Eigen::Vector3d> x = solve_zero_rate_dps(model)) return *x;
  throw Error("cannot find the raw output at which the model gives zero rate");
}

// The range the dropped part is measured over: --range-dps, else the model's own for the stacks
// (a linear model: the raw outputs of the rates it was calibrated over), else export_range.
ExportRange stack_range(const Model& model, const ExportOptions& options) {
  const ExportType& type = export_type_of(model);
  return type.stack_range ? type.stack_range(model, options) : export_range(model, options);
}

// The gyro: what the offsets leave of the model over the range, in deg/s and as a share of the
// rate; the share is the model's exact one where its export entry knows it (a linear model's).
void measure_gyro(const Model& model,
                  const Eigen::Vector3d& offset_dps,
                  const ExportOptions& options,
                  ParameterFile& f) {
  std::vector<Eigen::Vector3d> inputs = golden_inputs(model, f.range);
  Rng rng(options.seed, Stream::export_vectors);
  const std::size_t draws = std::min<std::size_t>(2000, options.test_inputs);
  for (std::size_t k = 0; k < draws; ++k) inputs.push_back(uniform_in(f.range, rng));
  const double floor_dps =
      0.01 * std::max(f.range.high_dps.cwiseAbs().maxCoeff(), f.range.low_dps.cwiseAbs().maxCoeff());
  double share = 0;
  for (const Eigen::Vector3d& raw : inputs) {
    const Eigen::Vector3d full = model.rate_dps(raw);
    if (!full.allFinite()) continue;
    const double e = (full - (raw - offset_dps)).norm();
    if (e > f.dropped_max_dps) {
      f.dropped_max_dps = e;
      f.dropped_worst_raw_dps = raw;
    }
    if (full.norm() >= floor_dps) share = std::max(share, e / full.norm());
  }
  const ExportType& type = export_type_of(model);
  if (type.stack_dropped) {
    share = type.stack_dropped(model, f.dropped);
  } else {
    f.dropped.push_back("scale factors and misalignment (the stack assumes 1 and 0)");
    f.dropped.push_back("the " + type.model + " model's nonlinearity" + type.nonlinearity_note);
  }
  f.dropped_percent = 100 * share;
  f.dropped.push_back(
      fmt::format("together: gyro rates off by up to {:.3g} % of the rate; up to {:.4g} deg/s over {}, at raw {} deg/s",
                  f.dropped_percent, f.dropped_max_dps, f.range.source, vec3(f.dropped_worst_raw_dps)));
}

// The accelerometer part: offsets b_a and per-axis scales 1 / K_a(i, i), so that the stack's
// (a - b_a) * scale leaves only the cross-axis terms of K_a, off by (S K_a - I) f for the force f.
void accel_parameters(const AccelCorrection& a, FlightStack stack, ParameterFile& f) {
  f.accel = true;
  f.accel_offset_mps2 = a.bias_mps2;
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) {
    f.accel_scale[i] = 1.0 / a.K(i, i);
    S(i, i) = f.accel_scale[i];
  }
  f.accel_dropped_percent =
      100 * Eigen::JacobiSVD<Eigen::Matrix3d>(S * a.K - Eigen::Matrix3d::Identity()).singularValues()[0];
  double cross = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (r != c) cross = std::max(cross, std::abs(a.K(r, c) / a.K(r, r)));
  f.dropped.push_back(fmt::format(
      "the accelerometer's misalignment: cross-axis terms up to {:.6f}, forces off by up to {:.3g} % ({:.3g} m/s^2 "
      "at 1 g)",
      cross, f.accel_dropped_percent, f.accel_dropped_percent / 100 * kStandardGravity));
  if (stack != FlightStack::ardupilot) return;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(a.bias_mps2[i]) > kArduPilotMaxAccelOffsetMps2)
      throw Error(fmt::format("INS_ACCOFFS_{} would be {:.4g} m/s^2: ArduPilot takes offsets within +-{:g} m/s^2",
                              "XYZ"[i], a.bias_mps2[i], kArduPilotMaxAccelOffsetMps2));
    if (!(f.accel_scale[i] >= kArduPilotMinAccelScale && f.accel_scale[i] <= kArduPilotMaxAccelScale))
      throw Error(fmt::format("INS_ACCSCAL_{} would be {:.4g}: ArduPilot takes scales from {:g} to {:g}", "XYZ"[i],
                              f.accel_scale[i], kArduPilotMinAccelScale, kArduPilotMaxAccelScale));
  }
}

// The file's text: '#' comment lines (escaped: a name from the command line or a file cannot start
// a line), then one line per parameter.
std::string file_text(const ParameterFile& f,
                      FlightStack stack,
                      const ExportOptions& options,
                      const std::string& device,
                      const std::string& type) {
  const std::string source = options.model_name.empty() ? "(not named)" : printable(options.model_name);
  const std::string about = fmt::format("{} from the gyrocal {} model {}{}; device: {}",
                                        f.accel ? "gyro and accelerometer calibration" : "gyro offsets", type, source,
                                        options.model_sha256.empty() ? "" : " (SHA-256 " + options.model_sha256 + ")",
                                        device.empty() ? "not named" : printable(device));
  std::string s;
  if (stack == FlightStack::px4) {
    s = "# QGroundControl parameter file, written by gyrocal " + std::string(kVersion) + "\n# " + about + "\n";
    s += "# Gyro offsets in rad/s, subtracted from the raw gyro by PX4";
    s += f.accel ? "; accelerometer offsets in m/s^2, subtracted before the scales multiply" : "";
    s += ". This file leaves the CAL_*_ID parameters unchanged.\n";
    if (f.thermal)
      s += "# Thermal offsets TC_G0_X0..X3 in rad/s per deg C^k about TC_G0_TREF, subtracted with the temperature held "
           "to [TMIN, TMAX]; CAL_GYRO0_?OFF are 0 so that the bias is not taken out twice.\n";
    s += "#\n# Vehicle-Id\tComponent-Id\tName\tValue\tType\n";
    for (const StackParameter& p : f.parameters)
      s += fmt::format("1\t1\t{}\t{}\t{}\n", p.name, p.text, p.integer ? 6 : 9);
  } else {
    s = "# ArduPilot parameter file, written by gyrocal " + std::string(kVersion) + "\n# " + about + "\n";
    s += "# Gyro offsets in rad/s, subtracted from the raw gyro by ArduPilot (first IMU)";
    s += f.accel ? "; accelerometer offsets in m/s^2, subtracted before the scales multiply" : "";
    s += ".\n";
    if (f.thermal)
      s += "# Thermal curve INS_TCAL1_GYR1..3 in 1e-6 rad/s per deg C^k about the middle of TMIN and TMAX, without a "
           "constant: that is INS_GYROFFS_?, taken at INS_GYR1_CALTEMP. A gyro calibration at boot replaces both, "
           "consistently.\n";
    for (const StackParameter& p : f.parameters) s += fmt::format("{},{}\n", p.name, p.text);
  }
  return s;
}

}  // namespace

StackParameter float_parameter(const std::string& name, double value, const char* unit) {
  const auto f = static_cast<float>(value);
  if (!std::isfinite(value) || !std::isfinite(f))
    throw Error(fmt::format("{} would be {:g} {}: not a number the stack's float parameter holds", name, value, unit));
  return {name, f, fmt::format("{}", f), false};
}

std::string to_string(FlightStack stack) { return std::string(kFlightStacks.name(stack)); }

ParameterFile export_parameters(const Model& whole,
                                FlightStack stack,
                                const ExportOptions& options,
                                const std::string& device) {
  options.validate();
  ParameterFile f;
  // A thermal model: its curve as the stack's thermal parameters, and the base model (when there
  // is one) as the stack's offsets and scales, measured as any model is.
  const ThermalCorrection* thermal = whole.thermal_correction();
  const Model* base = thermal != nullptr ? dynamic_cast<const ThermalModel&>(whole).base() : &whole;
  if (base == nullptr) {
    thermal_parameters(*thermal, stack, options, f);
    f.text = file_text(f, stack, options, device, whole.type());
    return f;
  }
  const Model& model = *base;
  const Eigen::Vector3d offset_dps = zero_rate_output(model);
  for (int i = 0; i < 3; ++i)
    if (!(std::abs(offset_dps[i]) <= kMaxOffsetDps))
      throw Error(
          fmt::format("the gyro's {} offset would be {:g} deg/s: beyond +-{:g} deg/s, the widest full scale "
                      "of MEMS gyros, it is no gyro's bias",
                      axis_name(i), offset_dps[i], kMaxOffsetDps));
  f.offset_rad_s = offset_dps * (kPi / 180.0);
  f.range = stack_range(model, options);
  measure_gyro(model, offset_dps, options, f);
  const char* xyz[] = {"X", "Y", "Z"};
  const bool px4 = stack == FlightStack::px4;
  if (thermal != nullptr)
    thermal_parameters(*thermal, stack, options, f);
  else
    for (int i = 0; i < 3; ++i)
      f.parameters.push_back(
          float_parameter(px4 ? fmt::format("CAL_GYRO0_{}OFF", xyz[i]) : fmt::format("INS_GYROFFS_{}", xyz[i]),
                          f.offset_rad_s[i], "rad/s"));
  if (const AccelCorrection* a = model.accel_correction()) {
    accel_parameters(*a, stack, f);
    for (int i = 0; i < 3; ++i)
      f.parameters.push_back(
          float_parameter(px4 ? fmt::format("CAL_ACC0_{}OFF", xyz[i]) : fmt::format("INS_ACCOFFS_{}", xyz[i]),
                          f.accel_offset_mps2[i], "m/s^2"));
    for (int i = 0; i < 3; ++i)
      f.parameters.push_back(float_parameter(
          px4 ? fmt::format("CAL_ACC0_{}SCALE", xyz[i]) : fmt::format("INS_ACCSCAL_{}", xyz[i]), f.accel_scale[i], ""));
  }
  f.text = file_text(f, stack, options, device, whole.type());
  return f;
}

std::string check_dropped(
    const ParameterFile& p, FlightStack stack, double max_dropped_percent, double max_dropped_dps, bool allow_partial) {
  const std::string format = to_string(stack);
  std::vector<std::string> excess;
  if (p.dropped_percent > max_dropped_percent)
    excess.push_back(fmt::format("gyro rates off by up to {:.3g} %, more than --max-dropped-percent {:g}",
                                 p.dropped_percent, max_dropped_percent));
  if (p.accel && p.accel_dropped_percent > max_dropped_percent)
    excess.push_back(fmt::format("accelerometer forces off by up to {:.3g} %, more than --max-dropped-percent {:g}",
                                 p.accel_dropped_percent, max_dropped_percent));
  if (max_dropped_dps > 0 && p.dropped_max_dps > max_dropped_dps)
    excess.push_back(fmt::format("gyro rates off by up to {:.4g} deg/s over {}, more than --max-dropped-dps {:g}",
                                 p.dropped_max_dps, p.range.source, max_dropped_dps));
  std::string list;
  for (const std::string& line : p.dropped) list += "\n  " + line;
  if (!excess.empty() && !allow_partial) {
    std::string why;
    for (const std::string& e : excess) why += "\n  " + e;
    throw Error(fmt::format(
        "{} cannot hold:{}\nThat leaves{}\nNothing written. Give --allow-partial to write the parameters anyway.",
        format, list, why));
  }
  return fmt::format("{} cannot hold, and this file leaves out:{}\n  ({})", format, list,
                     excess.empty() ? fmt::format("within --max-dropped-percent {:g}", max_dropped_percent)
                                    : "written anyway: --allow-partial");
}

}  // namespace gyrocal
