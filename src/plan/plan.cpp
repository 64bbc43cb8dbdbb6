#include "gyrocal/plan/plan.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"

namespace gyrocal {

namespace {

// A frame is written by its name and also read by the letter of the axis it turns about.
constexpr EnumTable<Frame, 6> kFrames{"frame",
                                      {{{Frame::outer, "outer"},
                                        {Frame::middle, "middle"},
                                        {Frame::inner, "inner"},
                                        {Frame::outer, "x"},
                                        {Frame::middle, "y"},
                                        {Frame::inner, "z"}}}};
constexpr EnumTable<PlanKind, 4> kPlanKinds{"plan kind",
                                            {{{PlanKind::calibration, "calibration"},
                                              {PlanKind::validation, "validation"},
                                              {PlanKind::still, "static"},
                                              {PlanKind::thermal, "thermal"}}}};

}  // namespace

Frame parse_frame(const std::string& name) { return kFrames.parse(name); }

std::string to_string(Frame f) { return std::string(kFrames.name(f)); }

std::string to_string(PlanKind k) { return std::string(kPlanKinds.name(k)); }

char axis_letter(Frame f) { return axis_letter(axis_index(f)); }

std::vector<Frame> parse_frames(const std::string& comma_list) {
  std::vector<Frame> frames;
  for (const std::string& item : split_list(comma_list)) {
    if (item.empty()) continue;
    const Frame f = parse_frame(item);
    for (Frame g : frames)
      if (g == f) throw_usage("frame '" + item + "' is listed twice");
    frames.push_back(f);
  }
  if (frames.empty()) throw_usage("no frame given: expected a list such as outer,middle,inner");
  return frames;
}

std::vector<PlanPhase> plan_timeline(const RatePlan& plan) {
  std::vector<PlanPhase> phases;
  phases.reserve(4 * plan.steps.size());
  double t = 0;
  for (std::size_t k = 0; k < plan.steps.size(); ++k) {
    const PlanStep& s = plan.steps[k];
    const double ramp = std::abs(s.rate_dps) / plan.accel_dps2;
    const double dir = s.rate_dps >= 0 ? 1.0 : -1.0;
    auto add = [&](PhaseKind kind, double duration, double start_dps, double slope_dps2) {
      phases.push_back({k, kind, t, t + duration, start_dps, slope_dps2});
      t += duration;
    };
    add(PhaseKind::ramp_up, ramp, 0.0, dir * plan.accel_dps2);
    add(PhaseKind::hold, s.hold_s, s.rate_dps, 0.0);
    add(PhaseKind::ramp_down, ramp, s.rate_dps, -dir * plan.accel_dps2);
    add(PhaseKind::rest, plan.rest_s, 0.0, 0.0);
  }
  return phases;
}

double RatePlan::ambient_c(double t_s) const {
  if (t_s <= ambient.front().t_s) return ambient.front().temp_c;
  if (t_s >= ambient.back().t_s) return ambient.back().temp_c;
  const auto it =
      std::upper_bound(ambient.begin(), ambient.end(), t_s, [](double t, const AmbientPoint& p) { return t < p.t_s; });
  const AmbientPoint& hi = *it;
  const AmbientPoint& lo = *(it - 1);
  return lo.temp_c + (hi.temp_c - lo.temp_c) * (t_s - lo.t_s) / (hi.t_s - lo.t_s);
}

double RatePlan::duration_s() const {
  const std::vector<PlanPhase> phases = plan_timeline(*this);
  return phases.empty() ? 0.0 : phases.back().end_s;
}

namespace {

// A plan with no steps yet, after checking the timing.
RatePlan empty_plan(PlanKind kind, const PlanTiming& t) {
  RatePlan plan;
  plan.kind = kind;
  plan.warmup_s = t.warmup_s;
  plan.accel_dps2 = t.accel_dps2;
  plan.rest_s = t.rest_s;
  return plan;
}

}  // namespace

RatePlan make_static_plan(double duration_s) {
  if (!(duration_s > 0 && duration_s <= kMaxPlanSeconds))
    throw_usage(fmt::format("a static log needs a length > 0 s and at most {:g} s", kMaxPlanSeconds));
  RatePlan plan;
  plan.kind = PlanKind::still;
  plan.rest_s = 0;
  plan.steps.push_back({Frame::outer, 0.0, duration_s});
  return plan;
}

void PlanTiming::validate() const {
  // Finite and at most a year each: a plan is a schedule a table can run, and its length must
  // give a countable number of samples.
  if (!(hold_s > 0 && hold_s <= kMaxPlanSeconds))
    throw_usage(fmt::format("the hold time must be > 0 s and at most {:g} s", kMaxPlanSeconds));
  if (!(warmup_s >= 0 && warmup_s <= kMaxPlanSeconds))
    throw_usage(fmt::format("the warm-up time must be from 0 to {:g} s", kMaxPlanSeconds));
  if (!(accel_dps2 > 0 && std::isfinite(accel_dps2)))
    throw_usage("the table acceleration must be a finite number > 0 deg/s^2");
  if (!(rest_s >= 0 && rest_s <= kMaxPlanSeconds))
    throw_usage(fmt::format("the rest time must be from 0 to {:g} s", kMaxPlanSeconds));
}

void SeriesPlanOptions::validate() const {
  timing.validate();
  if (!(min_dps > 0)) throw_usage("the minimum rate must be > 0 deg/s");
  if (!(max_dps >= min_dps) || !std::isfinite(max_dps))
    throw_usage("the maximum rate must be a finite number >= the minimum rate (deg/s)");
  if (frames.empty()) throw_usage("the plan needs at least one frame");
  if (!(zero_hold_s >= 0)) throw_usage("the zero-rate hold must be >= 0 s");
  if (threshold_test && !(threshold_min_dps > 0 && threshold_min_dps < min_dps))
    throw_usage("the threshold test's smallest rate must be > 0 and below the series' smallest rate (deg/s)");
  if (resolution_base_dps != 0) {
    if (!std::isfinite(resolution_base_dps))
      throw_usage("the resolution test's base rate must be a finite number (deg/s)");
    // Steps below 1e-6 deg/s would vanish in the plan file's rates (and in any table's setting).
    if (!(resolution_min_step_dps >= 1e-6 && resolution_max_step_dps >= resolution_min_step_dps &&
          std::isfinite(resolution_max_step_dps)))
      throw_usage("the resolution test's steps need 1e-6 deg/s <= smallest <= largest, both finite");
  }
}

void RateListPlanOptions::validate() const {
  timing.validate();
  if (rates_dps.empty()) throw_usage("the rate list is empty");
  if (frames.empty()) throw_usage("the plan needs at least one frame");
  for (double r : rates_dps)
    if (!std::isfinite(r)) throw_usage("a rate in the list is not a finite number");
}

namespace {

// A made plan keeps to the same bound on its whole length as a read one.
RatePlan checked(RatePlan plan) {
  if (!(plan.duration_s() <= kMaxPlanSeconds))
    throw_usage(fmt::format("the plan would last {:.4g} s; at most {:g} s (a year) is accepted", plan.duration_s(),
                            kMaxPlanSeconds));
  return plan;
}

}  // namespace

RatePlan make_series_plan(const SeriesPlanOptions& o) {
  o.validate();
  RatePlan plan = empty_plan(PlanKind::calibration, o.timing);
  plan.series = to_string(o.series);
  const std::vector<double> magnitudes = series_values(o.series, o.min_dps, o.max_dps);
  std::vector<double> small, steps;
  if (o.threshold_test) {
    for (double v : series_values(o.series, o.threshold_min_dps, o.min_dps))
      if (v < o.min_dps) small.push_back(v);
  }
  if (o.resolution_base_dps != 0) steps = series_values(o.series, o.resolution_min_step_dps, o.resolution_max_step_dps);
  const double hold = o.timing.hold_s;
  const double base = o.resolution_base_dps;
  for (Frame f : o.frames) {
    plan.steps.push_back({f, 0.0, o.zero_hold_s > 0 ? o.zero_hold_s : hold});
    for (double v : small) {
      plan.steps.push_back({f, v, hold});
      plan.steps.push_back({f, -v, hold});
      plan.steps.push_back({f, 0.0, hold});
    }
    for (double m : magnitudes) {
      plan.steps.push_back({f, m, hold});
      plan.steps.push_back({f, -m, hold});
    }
    if (!steps.empty()) {
      plan.steps.push_back({f, base, hold});
      for (double d : steps) {
        // Rounded to 1e-9 deg/s so that the plan file shows the decimal the user expects.
        const double sign = base < 0 ? -1.0 : 1.0;
        plan.steps.push_back({f, std::round((base + sign * d) * 1e9) / 1e9, hold});
        plan.steps.push_back({f, base, hold});
      }
    }
  }
  return checked(std::move(plan));
}

RatePlan make_rate_list_plan(const RateListPlanOptions& o) {
  o.validate();
  RatePlan plan = empty_plan(PlanKind::validation, o.timing);
  for (Frame f : o.frames)
    for (double r : o.rates_dps) plan.steps.push_back({f, r, o.timing.hold_s});
  return checked(std::move(plan));
}

Json to_json(const RatePlan& plan) {
  Json steps = Json::array();
  for (const PlanStep& s : plan.steps)
    steps.push_back({{"frame", to_string(s.frame)}, {"rate_dps", s.rate_dps}, {"hold_s", s.hold_s}});
  Json doc = {{"format", format_tag("plan", 1)}, {"kind", to_string(plan.kind)}, {"warmup_s", plan.warmup_s},
              {"accel_dps2", plan.accel_dps2},   {"rest_s", plan.rest_s},        {"steps", steps}};
  if (!plan.series.empty()) doc["series"] = plan.series;
  if (!plan.ambient.empty()) {
    Json ambient = Json::array();
    for (const AmbientPoint& p : plan.ambient) ambient.push_back({{"t_s", p.t_s}, {"temp_c", p.temp_c}});
    doc["ambient"] = ambient;
  }
  return doc;
}

RatePlan plan_from_json(const Json& doc, const std::string& source) {
  check_format(doc, "plan", 1, source);
  JsonObject o(doc, source);
  RatePlan plan;
  plan.source = source;
  const std::string kind = o.string_or("kind", "calibration");
  if (const auto k = kPlanKinds.find(kind))
    plan.kind = *k;
  else
    o.fail("kind", kPlanKinds.expected());
  plan.series = o.string_or("series", "");
  plan.warmup_s = o.non_negative_or("warmup_s", 0.0);
  plan.accel_dps2 = o.positive("accel_dps2");
  plan.rest_s = o.non_negative_or("rest_s", 0.0);
  const Json& steps = o.array("steps");
  if (steps.empty()) o.fail("steps", "at least one step");
  for (std::size_t i = 0; i < steps.size(); ++i) {
    JsonObject s(steps[i], source, "steps[" + std::to_string(i) + "]");
    PlanStep step;
    const std::string frame = s.string("frame");
    if (frame != "outer" && frame != "middle" && frame != "inner") s.fail("frame", kFrames.expected());
    step.frame = parse_frame(frame);
    step.rate_dps = s.number("rate_dps");
    step.hold_s = s.positive("hold_s");
    if (step.hold_s > kMaxPlanSeconds) s.fail("hold_s", fmt::format("a hold of at most {:g} s", kMaxPlanSeconds));
    plan.steps.push_back(step);
  }
  if (o.has("ambient")) {
    const Json& ambient = o.array("ambient");
    for (std::size_t i = 0; i < ambient.size(); ++i) {
      JsonObject a(ambient[i], source, "ambient[" + std::to_string(i) + "]");
      AmbientPoint p{a.number("t_s"), a.number("temp_c")};
      if (!(p.t_s >= 0)) a.fail("t_s", "a time >= 0 s");
      if (!(p.t_s <= kMaxPlanSeconds)) a.fail("t_s", fmt::format("a time of at most {:g} s", kMaxPlanSeconds));
      if (!(p.temp_c >= kMinAmbientC && p.temp_c <= kMaxAmbientC))
        a.fail("temp_c", fmt::format("a temperature from {:g} to {:g} deg C", kMinAmbientC, kMaxAmbientC));
      if (!plan.ambient.empty() && !(p.t_s >= plan.ambient.back().t_s))
        a.fail("t_s", "a time no earlier than the point before's");
      plan.ambient.push_back(p);
    }
    if (plan.ambient.empty()) o.fail("ambient", "at least one point (or no \"ambient\" at all)");
  }
  if (plan.warmup_s > kMaxPlanSeconds) o.fail("warmup_s", fmt::format("a warm-up of at most {:g} s", kMaxPlanSeconds));
  if (plan.rest_s > kMaxPlanSeconds) o.fail("rest_s", fmt::format("a rest of at most {:g} s", kMaxPlanSeconds));
  if (!(plan.duration_s() <= kMaxPlanSeconds))
    o.fail("steps", fmt::format("a schedule of at most {:g} s in all (this one lasts {:.4g} s)", kMaxPlanSeconds,
                                plan.duration_s()));
  return plan;
}

RatePlan read_plan(const std::string& path) {
  return with_json_errors(path, [&] { return plan_from_json(read_json_file(path), path); });
}

void write_plan(const std::string& path, const RatePlan& plan) { write_json_file(path, to_json(plan)); }

}  // namespace gyrocal
