#include "gyrocal/evaluate/turns.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/rotation.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/models/thermal.hpp"

namespace gyrocal {

namespace {

// The angles of rows [first, last): each row's rate evaluated once, for both integrals.
template <class Rate>
TurnAngles angles_of(const Rate& rate, const std::vector<double>& t, std::size_t first, std::size_t last) {
  std::vector<Eigen::Vector3d> w;
  w.reserve(last - first);
  for (std::size_t k = first; k < last; ++k) w.push_back(rate(k));
  TurnAngles a;
  a.rotation_deg = rotation_angle_deg(integrate_rates([&](std::size_t k) { return w[k - first]; }, t, first, last));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t k = first; k < last; ++k) sum += w[k - first] * (t[k + 1] - t[k]);
  a.axis = sum.norm() > 0 ? Eigen::Vector3d(sum.normalized()) : Eigen::Vector3d::Zero();
  a.unwrapped_deg = std::abs(sum.dot(a.axis));
  return a;
}

}  // namespace

TurnTest check_turns(const RateLog& log, const Model& model, const StaticOptions& options, double min_angle_deg) {
  const StaticDetection d = detect_static(log, options);
  const std::vector<double>& t = log.t_s();
  const bool accel = log.has("ax") && log.has("ay") && log.has("az");
  const AccelCorrection* ac = model.accel_correction();
  if (ac && ac->has_g_sensitivity && !accel)
    throw_at(log.source, 0, "the model removes the gyro's g-sensitivity, which needs ax,ay,az; the log has none");
  auto raw = [&](std::size_t k) -> Eigen::Vector3d {
    return {log.raw_dps(0)[k], log.raw_dps(1)[k], log.raw_dps(2)[k]};
  };
  // A thermal model's offset is removed, sample by sample, from what the model compensates.
  std::array<std::vector<double>, 3> warm;
  if (const ThermalCorrection* tc = model.thermal_correction()) {
    if (!log.has("temp"))
      throw_at(log.source, 0, "the model has a thermal part, which needs the gyro's temperature: the log has no temp");
    for (int i = 0; i < 3; ++i) warm[static_cast<std::size_t>(i)] = log.raw_dps(i);
    double* g[3] = {warm[0].data(), warm[1].data(), warm[2].data()};
    ThermalState state;
    remove_thermal_offset(*tc, t.data(), log.column("temp").data(), g, log.rows(), state);
  }
  auto model_in = [&](std::size_t k) -> Eigen::Vector3d {
    return warm[0].empty() ? raw(k) : Eigen::Vector3d(warm[0][k], warm[1][k], warm[2][k]);
  };
  TurnTest test;
  std::vector<TurnCheck>& out = test.turns;
  if (d.has_accel)
    for (const StaticInterval& r : d.intervals)
      test.rests.push_back({r.start_s, r.end_s, r.accel_mean_mps2.norm(),
                            ac ? ac->specific_force_mps2(r.accel_mean_mps2).norm() : r.accel_mean_mps2.norm()});
  for (std::size_t i = 0; i + 1 < d.intervals.size(); ++i) {
    const StaticInterval& a = d.intervals[i];
    const StaticInterval& b = d.intervals[i + 1];
    TurnCheck c;
    c.first = a.last;
    c.last = b.first;
    c.start_s = t[c.first];
    c.end_s = t[c.last];
    c.rest_bias_removed =
        angles_of([&](std::size_t k) { return Eigen::Vector3d(raw(k) - a.gyro_mean_dps); }, t, c.first, c.last);
    if (c.rest_bias_removed.unwrapped_deg < min_angle_deg) continue;
    c.raw = angles_of(raw, t, c.first, c.last);
    c.compensated = angles_of(
        [&](std::size_t k) {
          if (!accel) return compensated_rate_dps(model, model_in(k), nullptr);
          const Eigen::Vector3d f(log.column("ax")[k], log.column("ay")[k], log.column("az")[k]);
          return compensated_rate_dps(model, model_in(k), &f);
        },
        t, c.first, c.last);
    if (d.has_accel) {
      const Eigen::Vector3d fa = ac ? ac->specific_force_mps2(a.accel_mean_mps2) : a.accel_mean_mps2;
      const Eigen::Vector3d fb = ac ? ac->specific_force_mps2(b.accel_mean_mps2) : b.accel_mean_mps2;
      c.gravity_moved_deg = std::acos(std::clamp(fa.normalized().dot(fb.normalized()), -1.0, 1.0)) / kDegToRad;
    }
    out.push_back(c);
  }
  return test;
}

double judged_angle_deg(const TurnAngles& a, double expected_deg) {
  return std::abs(expected_deg) > 180 || a.unwrapped_deg > 180 ? a.unwrapped_deg : a.rotation_deg;
}

std::string turns_table(const TurnTest& test, double expected_deg) {
  const std::vector<TurnCheck>& turns = test.turns;
  std::string s;
  const bool cmp = expected_deg != 0;
  s += fmt::format("{:>9} {:>9}  {:>22}  {:>22}  {:>22}  {:>17}\n", "start_s", "end_s", "raw deg",
                   "rest bias removed deg", "compensated deg", "gravity moved deg");
  auto cell = [&](const TurnAngles& a) {
    const double v = judged_angle_deg(a, expected_deg);
    return cmp ? fmt::format("{:9.3f} ({:+8.3f})", v, v - std::abs(expected_deg)) : fmt::format("{:9.3f}", v);
  };
  for (const TurnCheck& c : turns)
    s += fmt::format("{:>9.2f} {:>9.2f}  {:>22}  {:>22}  {:>22}  {:>17}\n", c.start_s, c.end_s, cell(c.raw),
                     cell(c.rest_bias_removed), cell(c.compensated),
                     c.gravity_moved_deg >= 0 ? fmt::format("{:.3f}", c.gravity_moved_deg) : "-");
  if (cmp) s += fmt::format("(in brackets: minus the expected {:g} deg)\n", std::abs(expected_deg));
  s += "gravity moved: the angle between the rests' gravity directions (the accelerometer, through the model's "
       "accelerometer part when it has one); the turn's own angle when its axis is horizontal\n";
  if (!test.rests.empty()) {
    s += fmt::format("\n{:>9} {:>9}  {:>14}  {:>14}\n", "rest from s", "to s", "|a| raw m/s^2", "|f| cal m/s^2");
    for (const RestGravity& r : test.rests)
      s += fmt::format("{:>11.2f} {:>9.2f}  {:>14.4f}  {:>14.4f}\n", r.start_s, r.end_s, r.raw_mps2, r.calibrated_mps2);
  }
  return s;
}

Json turns_to_json(const TurnTest& test, double expected_deg) {
  const bool cmp = expected_deg != 0;
  auto angles = [&](const TurnAngles& a) {
    const double v = judged_angle_deg(a, expected_deg);
    Json j = {{"angle_deg", v},
              {"rotation_deg", a.rotation_deg},
              {"unwrapped_deg", a.unwrapped_deg},
              {"axis", to_json(a.axis)}};
    if (cmp) j["error_deg"] = v - std::abs(expected_deg);
    return j;
  };
  Json turns = Json::array();
  for (const TurnCheck& c : test.turns)
    turns.push_back({{"first_row", c.first},
                     {"last_row", c.last},
                     {"start_s", c.start_s},
                     {"end_s", c.end_s},
                     {"raw", angles(c.raw)},
                     {"rest_bias_removed", angles(c.rest_bias_removed)},
                     {"compensated", angles(c.compensated)},
                     {"gravity_moved_deg", c.gravity_moved_deg >= 0 ? Json(c.gravity_moved_deg) : Json(nullptr)}});
  Json rests = Json::array();
  for (const RestGravity& r : test.rests)
    rests.push_back({{"start_s", r.start_s},
                     {"end_s", r.end_s},
                     {"gravity_raw_mps2", r.raw_mps2},
                     {"gravity_calibrated_mps2", r.calibrated_mps2}});
  Json doc = {{"format", format_tag("turns", 1)}, {"turns", turns}, {"rests", rests}};
  doc["expected_deg"] = cmp ? Json(std::abs(expected_deg)) : Json(nullptr);
  return doc;
}

}  // namespace gyrocal
