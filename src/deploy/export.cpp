// Export's options and tolerances, a model's numeric form and the raw range it is exported for.
// The rest of the export: the forms of each model type (form_*.cpp, through the registry of
// export_types.hpp), the golden vectors and the measurement (golden.cpp), the C header
// (c_header.cpp), the accelerometer part (accel_part.cpp), the chip costs (chip_costs.cpp) and
// the flight stacks' parameter files (flight_params.cpp).
#include "gyrocal/deploy/export.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"

namespace gyrocal {

std::string to_string(Numeric n) { return std::string(kNumerics.name(n)); }
Numeric parse_numeric(const std::string& name) { return kNumerics.parse(name); }

double tolerance_dps(Numeric n, double rate_dps) {
  switch (n) {
    case Numeric::f64:
      return kF64ToleranceDps;
    case Numeric::f32:
      return kF32ToleranceDps + kF32RelativeTolerance * std::abs(rate_dps);
    case Numeric::q31:
      return kQ31RateLsbDps;
  }
  return 0;
}

std::string tolerance_text(Numeric n) {
  switch (n) {
    case Numeric::f64:
      return fmt::format("{:g} deg/s", kF64ToleranceDps);
    case Numeric::f32:
      return fmt::format("{:g} deg/s + {:.2g} |rate|", kF32ToleranceDps, kF32RelativeTolerance);
    case Numeric::q31:
      return "1 output LSB (2^-16 deg/s) for the same counts";
  }
  return "";
}

// Lower case only: the header's macros and include guard are the prefix in upper case, so that two
// prefixes differing in case alone ("gyro", "Gyro") would collide in one program.
void ExportOptions::validate() const {
  auto non_negative = [](double v, const char* flag, const char* unit) {
    if (!(v >= 0 && std::isfinite(v))) throw_usage(fmt::format("{} must be >= 0 {} and finite", flag, unit));
  };
  non_negative(lsb_per_dps, "--lsb-per-dps", "LSB/(deg/s)");
  non_negative(accel_lsb_per_g, "--accel-lsb-per-g", "LSB/g");
  non_negative(range_dps, "--range-dps", "deg/s");
  if (test_inputs < 1 || test_inputs > kMaxTestInputs)
    throw_usage(fmt::format("the accuracy measurement needs 1 to {} test inputs", kMaxTestInputs));
  if (device_id != -1 && !(device_id >= 0 && device_id <= 4294967295LL))
    throw_usage("--device-id must be a device id from 0 to 4294967295");
}

void check_c_prefix(const std::string& prefix) {
  const auto lower = [](char c) { return c >= 'a' && c <= 'z'; };
  const bool ok =
      !prefix.empty() && prefix.size() <= 24 && lower(prefix[0]) &&
      std::all_of(prefix.begin(), prefix.end(), [&](char c) { return lower(c) || (c >= '0' && c <= '9') || c == '_'; });
  if (!ok)
    throw_usage(
        fmt::format("--prefix '{}': expected a C identifier of 1 to 24 lower-case letters, digits and '_', starting "
                    "with a letter (its macros are the prefix in upper case)",
                    printable(prefix)));
}

std::int16_t saturate_int16(double counts) {
  const double c = std::round(counts);
  if (std::isnan(c)) return 0;
  return static_cast<std::int16_t>(std::clamp(c, -32768.0, 32767.0));
}

std::int16_t to_counts(double raw_dps, double lsb_per_dps) { return saturate_int16(raw_dps * lsb_per_dps); }

std::unique_ptr<Compensator> make_compensator(const Model& model, const ExportOptions& options) {
  if (options.numeric == Numeric::q31 && !(options.lsb_per_dps > 0))
    throw_usage("--numeric q31 takes int16 counts: give --lsb-per-dps");
  return export_type_of(model).make(model, options.numeric, options.lsb_per_dps);
}

// ---------------------------------------------------------------- range and vectors

namespace {

// The largest raw output magnitude a linear model is exported for when neither --range-dps nor a
// sensitivity says: the widest full scale of common MEMS gyros.
constexpr double kDefaultLinearRangeDps = 2000;

}  // namespace

Eigen::Vector3d uniform_in(const ExportRange& range, Rng& rng) {
  Eigen::Vector3d x;
  for (int i = 0; i < 3; ++i) x[i] = range.low_dps[i] + (range.high_dps[i] - range.low_dps[i]) * rng.uniform();
  return x;
}

ExportRange export_range(const Model& model, const ExportOptions& options) {
  ExportRange r;
  if (options.range_dps > 0) {
    r.low_dps = Eigen::Vector3d::Constant(-options.range_dps);
    r.high_dps = Eigen::Vector3d::Constant(options.range_dps);
    r.source = fmt::format("+-{:g} deg/s on every axis (--range-dps)", options.range_dps);
  } else if (const ExportType& type = export_type_of(model); type.calibrated_range) {
    r = type.calibrated_range(model);
  } else if (options.lsb_per_dps > 0) {
    const double full = 32767.0 / options.lsb_per_dps;
    r.low_dps = Eigen::Vector3d::Constant(-full);
    r.high_dps = Eigen::Vector3d::Constant(full);
    r.source = fmt::format("+-{:.6g} deg/s, the int16 full scale at {:g} LSB/(deg/s)", full, options.lsb_per_dps);
  } else {
    r.low_dps = Eigen::Vector3d::Constant(-kDefaultLinearRangeDps);
    r.high_dps = Eigen::Vector3d::Constant(kDefaultLinearRangeDps);
    r.source = fmt::format("+-{:g} deg/s: a linear model holds at any rate (set --range-dps)", kDefaultLinearRangeDps);
  }
  if (options.lsb_per_dps > 0) {
    const double full = 32767.0 / options.lsb_per_dps;
    for (int i = 0; i < 3; ++i) {
      r.low_dps[i] = std::max(r.low_dps[i], -full);
      r.high_dps[i] = std::min(r.high_dps[i], full);
    }
  }
  return r;
}

std::string vec3(const Eigen::Vector3d& v, const char* format) {
  return fmt::format("({}, {}, {})", fmt::format(fmt::runtime(format), v[0]), fmt::format(fmt::runtime(format), v[1]),
                     fmt::format(fmt::runtime(format), v[2]));
}

}  // namespace gyrocal
