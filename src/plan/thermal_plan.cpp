// Thermal plans: a static session in a chamber's sweep, and a rate plan run at several soaks.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/plan/plan.hpp"

namespace gyrocal {

namespace {

void check_chamber_c(double c, const char* flag) {
  if (!(c >= kMinAmbientC && c <= kMaxAmbientC))
    throw_usage(
        fmt::format("plan: {} must be a temperature from {:g} to {:g} deg C", flag, kMinAmbientC, kMaxAmbientC));
}

void check_ramp(double ramp_c_per_min, double soak_min) {
  // 20 C/min is beyond any chamber's ramp and far beyond what a board's temperature can follow.
  if (!(ramp_c_per_min > 0 && ramp_c_per_min <= 20))
    throw_usage("plan: --ramp-c-per-min must be more than 0 and at most 20 deg C/min");
  if (!(soak_min >= 0 && soak_min * 60 <= kMaxPlanSeconds))
    throw_usage(fmt::format("plan: --soak-min must be from 0 to {:g} min", kMaxPlanSeconds / 60));
}

double ramp_s(double from_c, double to_c, double ramp_c_per_min) {
  return std::abs(to_c - from_c) / ramp_c_per_min * 60.0;
}

}  // namespace

void ThermalPlanOptions::validate() const {
  check_chamber_c(from_c, "--from-c");
  check_chamber_c(to_c, "--to-c");
  // ArduPilot's learning needs 15 C of rise and PX4 advises 24 C; 1 C is no sweep at all.
  if (!(std::abs(to_c - from_c) >= 1))
    throw_usage("plan --thermal: --from-c and --to-c must be at least 1 deg C apart (a calibration needs 10 or more)");
  check_ramp(ramp_c_per_min, soak_min);
  if (!(warmup_s >= 0 && warmup_s <= kMaxPlanSeconds))
    throw_usage(fmt::format("the warm-up time must be from 0 to {:g} s", kMaxPlanSeconds));
}

RatePlan make_thermal_plan(const ThermalPlanOptions& o) {
  o.validate();
  RatePlan plan;
  plan.kind = PlanKind::thermal;
  plan.warmup_s = o.warmup_s;
  plan.rest_s = 0;
  const double soak = o.soak_min * 60.0, ramp = ramp_s(o.from_c, o.to_c, o.ramp_c_per_min);
  double t = 0;
  auto point = [&](double at, double c) { plan.ambient.push_back({at, c}); };
  point(t, o.from_c);
  t += soak;
  if (soak > 0) point(t, o.from_c);
  t += ramp;
  point(t, o.to_c);
  t += soak;
  if (soak > 0) point(t, o.to_c);
  if (o.cycle) {
    t += ramp;
    point(t, o.from_c);
    t += soak;
    if (soak > 0) point(t, o.from_c);
  }
  if (!(t <= kMaxPlanSeconds))
    throw_usage(
        fmt::format("plan --thermal: the session would last {:.4g} s; at most {:g} s (a year)", t, kMaxPlanSeconds));
  plan.steps.push_back({Frame::outer, 0.0, t});
  return plan;
}

RatePlan with_soaks(const RatePlan& base, const std::vector<double>& temps_c, double ramp_c_per_min, double soak_min) {
  if (temps_c.empty()) throw_usage("plan: --temperatures lists no temperature");
  for (double c : temps_c) check_chamber_c(c, "every temperature of --temperatures");
  check_ramp(ramp_c_per_min, soak_min);
  if (!(soak_min > 0)) throw_usage("plan --temperatures: --soak-min must be more than 0 (the board must settle)");
  RatePlan plan = base;
  plan.steps.clear();
  std::vector<std::size_t> soak_steps;
  for (std::size_t k = 0; k < temps_c.size(); ++k) {
    const double ramp = k == 0 ? 0.0 : ramp_s(temps_c[k - 1], temps_c[k], ramp_c_per_min);
    soak_steps.push_back(plan.steps.size());
    plan.steps.push_back({base.steps.front().frame, 0.0, ramp + soak_min * 60.0});
    plan.steps.insert(plan.steps.end(), base.steps.begin(), base.steps.end());
  }
  if (!(plan.duration_s() <= kMaxPlanSeconds))
    throw_usage(fmt::format("plan --temperatures: the plan would last {:.4g} s; at most {:g} s (a year)",
                            plan.duration_s(), kMaxPlanSeconds));
  const std::vector<PlanPhase> phases = plan_timeline(plan);
  plan.ambient.push_back({0.0, temps_c.front()});
  for (std::size_t k = 1; k < temps_c.size(); ++k) {
    const auto hold = std::find_if(phases.begin(), phases.end(), [&](const PlanPhase& p) {
      return p.step == soak_steps[k] && p.kind == PhaseKind::hold;
    });
    const double ramp = ramp_s(temps_c[k - 1], temps_c[k], ramp_c_per_min);
    plan.ambient.push_back({hold->start_s, temps_c[k - 1]});
    plan.ambient.push_back({hold->start_s + ramp, temps_c[k]});
  }
  return plan;
}

std::string thermal_instructions(const RatePlan& plan) {
  if (plan.ambient.empty()) return "";
  std::string out;
  const bool still = plan.kind == PlanKind::thermal;
  out += still ? "A static thermal session: the board lies still for the whole log.\n"
               : "A rate-table run at each soak temperature; the table rests while the chamber moves.\n";
  out += fmt::format(
      "1. Put the board in the chamber (a freezer and the room do for a warm-up sweep), {}, and let it soak "
      "unpowered at {:g} deg C until it is there (30 min or more).\n",
      still ? "on a still surface, not on a fan's mount" : "on the rate table", plan.ambient.front().temp_c);
  out += fmt::format(
      "2. Power it and log t, gx, gy, gz and temp (the gyro's own temperature sensor, not the chamber's) for the "
      "{:g} s warm-up and then the {:.0f} s of the plan; the warm-up is not used.\n",
      plan.warmup_s, plan.duration_s());
  out += "3. Run the chamber through (log time s, air deg C), ramping linearly between points:\n";
  for (const AmbientPoint& p : plan.ambient) out += fmt::format("     {:10.0f}  {:7.2f}\n", p.t_s, p.temp_c);
  out += still ? "4. Do not touch or move the board until the log ends: every motion is read as bias.\n"
               : "4. Start the table's schedule with the log; it rests at zero rate during each ramp and soak.\n";
  return out;
}

}  // namespace gyrocal
