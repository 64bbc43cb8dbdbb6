#include "gyrocal/plan/plan.hpp"

#include <cmath>
#include <sstream>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"

namespace gyrocal {

Frame parse_frame(const std::string& name) {
  if (name == "outer" || name == "x") return Frame::outer;
  if (name == "middle" || name == "y") return Frame::middle;
  if (name == "inner" || name == "z") return Frame::inner;
  throw_usage("unknown frame '" + name + "': expected outer, middle or inner");
}

std::string to_string(Frame f) {
  switch (f) {
    case Frame::outer: return "outer";
    case Frame::middle: return "middle";
    case Frame::inner: return "inner";
  }
  return "outer";
}

char axis_letter(Frame f) { return axis_letter(axis_index(f)); }

std::vector<Frame> parse_frames(const std::string& comma_list) {
  std::vector<Frame> frames;
  std::stringstream ss(comma_list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const Frame f = parse_frame(item);
    for (Frame g : frames)
      if (g == f) throw_usage("frame '" + item + "' is listed twice");
    frames.push_back(f);
  }
  if (frames.empty()) throw_usage("no frame given: expected a list such as outer,middle,inner");
  return frames;
}

double ramp_s(double rate_dps, double accel_dps2) { return 2.0 * std::abs(rate_dps) / accel_dps2; }

double RatePlan::duration_s() const {
  double total = 0;
  for (const PlanStep& s : steps) total += s.hold_s + ramp_s(s.rate_dps, accel_dps2) + rest_s;
  return total;
}

// A plan with no steps yet, after checking the timing.
static RatePlan empty_plan(const std::string& kind, const PlanTiming& t) {
  if (!(t.hold_s > 0)) throw_usage("the hold time must be > 0 s");
  if (!(t.warmup_s >= 0)) throw_usage("the warm-up time must be >= 0 s");
  if (!(t.accel_dps2 > 0)) throw_usage("the table acceleration must be > 0 deg/s^2");
  if (!(t.rest_s >= 0)) throw_usage("the rest time must be >= 0 s");
  RatePlan plan;
  plan.kind = kind;
  plan.warmup_s = t.warmup_s;
  plan.accel_dps2 = t.accel_dps2;
  plan.rest_s = t.rest_s;
  return plan;
}

RatePlan make_series_plan(const SeriesPlanOptions& o) {
  RatePlan plan = empty_plan("calibration", o.timing);
  if (!(o.min_dps > 0)) throw_usage("the minimum rate must be > 0 deg/s");
  if (!(o.max_dps >= o.min_dps)) throw_usage("the maximum rate must be >= the minimum rate (deg/s)");
  if (o.frames.empty()) throw_usage("the plan needs at least one frame");
  plan.series = to_string(o.series);
  if (!(o.zero_hold_s >= 0)) throw_usage("the zero-rate hold must be >= 0 s");
  const std::vector<double> magnitudes = series_values(o.series, o.min_dps, o.max_dps);
  std::vector<double> small, steps;
  if (o.threshold_test) {
    if (!(o.threshold_min_dps > 0 && o.threshold_min_dps < o.min_dps))
      throw_usage("the threshold test's smallest rate must be > 0 and below the series' smallest rate (deg/s)");
    for (double v : series_values(o.series, o.threshold_min_dps, o.min_dps))
      if (v < o.min_dps) small.push_back(v);
  }
  if (o.resolution_base_dps != 0) {
    if (!std::isfinite(o.resolution_base_dps)) throw_usage("the resolution test's base rate must be a finite number (deg/s)");
    if (!(o.resolution_min_step_dps > 0 && o.resolution_max_step_dps >= o.resolution_min_step_dps))
      throw_usage("the resolution test's steps need 0 < smallest <= largest (deg/s)");
    steps = series_values(o.series, o.resolution_min_step_dps, o.resolution_max_step_dps);
  }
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
  return plan;
}

RatePlan make_rate_list_plan(const RateListPlanOptions& o) {
  RatePlan plan = empty_plan("validation", o.timing);
  if (o.rates_dps.empty()) throw_usage("the rate list is empty");
  if (o.frames.empty()) throw_usage("the plan needs at least one frame");
  for (Frame f : o.frames)
    for (double r : o.rates_dps) {
      if (!std::isfinite(r)) throw_usage("a rate in the list is not a finite number");
      plan.steps.push_back({f, r, o.timing.hold_s});
    }
  return plan;
}

Json to_json(const RatePlan& plan) {
  Json steps = Json::array();
  for (const PlanStep& s : plan.steps)
    steps.push_back({{"frame", to_string(s.frame)}, {"rate_dps", s.rate_dps}, {"hold_s", s.hold_s}});
  Json doc = {{"format", format_tag("plan", 1)},
              {"kind", plan.kind},
              {"warmup_s", plan.warmup_s},
              {"accel_dps2", plan.accel_dps2},
              {"rest_s", plan.rest_s},
              {"steps", steps}};
  if (!plan.series.empty()) doc["series"] = plan.series;
  return doc;
}

RatePlan plan_from_json(const Json& doc, const std::string& source) {
  check_format(doc, "plan", 1, source);
  JsonObject o(doc, source);
  RatePlan plan;
  plan.kind = o.string_or("kind", "calibration");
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
    if (frame != "outer" && frame != "middle" && frame != "inner") s.fail("frame", "outer, middle or inner");
    step.frame = parse_frame(frame);
    step.rate_dps = s.number("rate_dps");
    step.hold_s = s.positive("hold_s");
    plan.steps.push_back(step);
  }
  return plan;
}

RatePlan read_plan(const std::string& path) { return plan_from_json(read_json_file(path), path); }

void write_plan(const std::string& path, const RatePlan& plan) { write_json_file(path, to_json(plan)); }

}  // namespace gyrocal
