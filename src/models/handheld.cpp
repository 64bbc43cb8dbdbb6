// The hand-held fit's entry point: the options, the annotation file, the rests (detected or
// annotated) checked, then the procedure's steps (multi_position.cpp, ferraris.cpp).
#include "gyrocal/models/handheld.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"

#include "handheld_session_internal.hpp"

namespace gyrocal {

using internal::kAccelNames;
using internal::Session;

namespace {

// A log in raw counts read as deg/s and m/s^2 finds no rest and would be told to adjust the
// detector: told what it is instead. A hand-held session spends most of its time still, so the
// medians are the rests' values: |a| near g, and each gyro axis near its bias, which no MEMS gyro
// has beyond +-50 deg/s (the MPU-6050's zero-rate output is within +-20 deg/s, its datasheet 6.1).
void check_units(const RateLog& log, double gravity_mps2) {
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  if (log.rows() == 0) return;
  std::vector<double> norm(log.rows());
  for (std::size_t r = 0; r < log.rows(); ++r)
    norm[r] = std::hypot(log.column(kAccelNames[0])[r], log.column(kAccelNames[1])[r], log.column(kAccelNames[2])[r]);
  const double a = median(std::move(norm));
  if (a > 3 * gravity_mps2)
    throw_at(log.source, 0,
             fmt::format("ax,ay,az read {:.6g} at their median |a|, not about {:g} m/s^2: raw counts? give "
                         "--accel-lsb-per-g (16384 for an MPU-6050 at +-2 g)",
                         a, gravity_mps2));
  if (a < 0.3 * gravity_mps2)
    throw_at(log.source, 0,
             fmt::format("ax,ay,az read {:.6g} at their median |a|, not about {:g} m/s^2: in g? they are read in m/s^2",
                         a, gravity_mps2));
  for (int i = 0; i < 3; ++i) {
    const double g = median(log.raw_dps(i));
    if (std::abs(g) > 50)
      throw_at(
          log.source, 0,
          fmt::format("g{} reads {:.6g} at its median, most of a hand-held session at rest: no gyro's bias is that "
                      "large in deg/s. Raw counts? give --lsb-per-dps (131 for an MPU-6050 at +-250 deg/s)",
                      axis_letter(i), g));
  }
}

}  // namespace

void HandheldFitOptions::validate() const {
  if (!(std::abs(turn_deg) >= 10 && std::abs(turn_deg) <= 3600))
    throw_usage(fmt::format("--turn-deg: expected a turn of 10 to 3600 deg either way, not {:g}", turn_deg));
  if (!(full_scale_dps > 0)) throw_usage("--full-scale-dps: expected the gyro's range, > 0 deg/s");
  if (!(gravity_mps2 > 9.7 && gravity_mps2 < 9.9))
    throw_usage(fmt::format("--gravity-mps2: expected Earth's gravity, 9.78 to 9.84 m/s^2, not {:g}", gravity_mps2));
  detect.validate();
  limits.validate();
}

void HandheldLimits::validate() const {
  const auto share = [](double v, const char* name) {
    if (!(v > 0 && v < 1))
      throw_usage(fmt::format("hand-held limit {}: expected a share above 0 and below 1, not {:g}", name, v));
  };
  share(scale_warning_fraction, "scale_warning_fraction");
  share(up_cosine, "up_cosine");
  share(turn_found_fraction, "turn_found_fraction");
  share(turn_warning_fraction, "turn_warning_fraction");
  if (min_rest_samples < 2) throw_usage("hand-held limit min_rest_samples: expected 2 samples or more");
  if (!(min_gravity_fraction > 0 && min_gravity_fraction < 1 && max_gravity_fraction > 1 &&
        std::isfinite(max_gravity_fraction)))
    throw_usage(
        "hand-held limits min_gravity_fraction and max_gravity_fraction: expected 0 < min < 1 < max (multiples of g)");
  if (!(min_accel_scale > 0 && min_accel_scale < 1 && max_accel_scale > 1 && std::isfinite(max_accel_scale)))
    throw_usage("hand-held limits min_accel_scale and max_accel_scale: expected 0 < min < 1 < max");
  if (!(g_fit_max_condition > 1 && gyro_fit_warn_condition > 1))
    throw_usage("hand-held limits g_fit_max_condition and gyro_fit_warn_condition: expected condition numbers above 1");
}

Parts read_parts(const std::string& path, ProcedureKind kind) {
  return with_json_errors(path, [&] {
    const Json doc = read_json_file(path);
    if (!doc.is_object() || doc.empty()) throw_at(path, 0, "expected an object {\"name\": [first_row, last_row], ...}");
    Parts parts;
    const JsonObject o(doc, path);
    for (const auto& [name, v] : doc.items()) {
      const bool turn = turn_axis(name).has_value();
      if (kind == ProcedureKind::ferraris && !turn) (void)face_up(name);
      if (kind == ProcedureKind::multi_position && name.ends_with("_rot"))
        o.fail(name, "a static pose: multi-position sessions have no annotated turns");
      if (!v.is_array() || v.size() != 2 || !v[0].is_number_unsigned() || !v[1].is_number_unsigned())
        o.fail(name, "[first_row, last_row]: two whole numbers, data rows counted from 0");
      const std::size_t a = v[0].get<std::size_t>(), b = v[1].get<std::size_t>();
      if (b <= a) o.fail(name, "first_row < last_row");
      parts.emplace_back(name, std::make_pair(a, b));
    }
    return parts;
  });
}

HandheldFit fit_handheld(const RateLog& log, const HandheldFitOptions& o, const StaticDetection* detection) {
  o.validate();
  for (const char* name : kAccelNames)
    if (!log.has(name))
      throw_at(log.source, 0,
               "the log has no ax,ay,az: a calibration without a rate table needs the accelerometer (m/s^2, or "
               "counts with --accel-lsb-per-g)");
  check_units(log, o.gravity_mps2);
  HandheldFit fit;
  fit.procedure = o.procedure;
  fit.detection = detection ? *detection : detect_static(log, o.detect);
  Session s{log, o, fit, {}, {}};
  if (!o.parts.empty()) {
    std::vector<std::pair<std::size_t, std::pair<std::string, std::pair<std::size_t, std::size_t>>>> rests;
    for (const auto& [name, rows] : o.parts) {
      if (rows.second >= log.rows())
        throw_at(log.source, 0,
                 fmt::format("--parts: {} ends at row {}, but the log has {} data rows (0 to {})", name, rows.second,
                             log.rows(), log.rows() - 1));
      if (!turn_axis(name) && rows.second - rows.first + 1 < o.limits.min_rest_samples)
        throw_at(log.source, 0,
                 fmt::format("--parts: the rest {} has {} rows: a rest needs {} samples at the least to average the "
                             "noise (a second or more is recommended)",
                             clipped(name), rows.second - rows.first + 1, o.limits.min_rest_samples));
      if (!turn_axis(name)) rests.push_back({rows.first, {name, rows}});
    }
    std::sort(rests.begin(), rests.end());
    for (const auto& [first, part] : rests) {
      s.rests.push_back(interval_of(log, part.second.first, part.second.second));
      s.names.push_back(part.first);
    }
  } else {
    s.rests = fit.detection.intervals;
    for (std::size_t k = 0; k < s.rests.size(); ++k)
      s.names.push_back(o.procedure == ProcedureKind::multi_position
                            ? (k == 0 ? std::string("initial_rest") : fmt::format("pose_{}", k))
                            : std::string());
  }
  for (const StaticInterval& r : s.rests)
    if (!(r.accel_mean_mps2.norm() > o.limits.min_gravity_fraction * o.gravity_mps2 &&
          r.accel_mean_mps2.norm() < o.limits.max_gravity_fraction * o.gravity_mps2))
      throw_at(log.source, 0,
               fmt::format("the rest at {:.1f} to {:.1f} s has |a| = {:.3g}: not gravity in m/s^2 (raw counts need "
                           "--accel-lsb-per-g)",
                           r.start_s, r.end_s, r.accel_mean_mps2.norm()));
  if (o.procedure == ProcedureKind::multi_position)
    s.multi_position();
  else
    s.ferraris();
  fit.model.handheld.procedure = o.procedure;
  fit.model.handheld.poses = fit.poses.size();
  s.gravity_spread();
  s.scale_warnings();
  return fit;
}

}  // namespace gyrocal
