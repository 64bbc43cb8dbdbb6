#include "gyrocal/plan/plan.hpp"

#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/plan/procedure.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

// plan --thermal and --temperatures.
struct ThermalPlanFlags {
  bool thermal = false;
  ThermalPlanOptions chamber;  // --from-c, --to-c, --ramp-c-per-min, --soak-min, --cycle
  std::string temperatures;
  CLI::Option* temperatures_option = nullptr;
};

void add_thermal_plan_flags(CLI::App* cmd, ThermalPlanFlags& f) {
  const std::string thermal = "Temperature";
  cmd->add_flag("--thermal", f.thermal,
                "Write a static thermal session and print its instructions: the board at rest while a chamber (or "
                "its own warm-up) sweeps the temperature")
      ->group(thermal);
  cmd->add_option("--from-c", f.chamber.from_c, "--thermal: the cold soak's temperature, deg C")
      ->capture_default_str()
      ->group(thermal);
  cmd->add_option("--to-c", f.chamber.to_c, "--thermal: the hot end, deg C (PX4 advises 24 C of rise at least)")
      ->capture_default_str()
      ->group(thermal);
  cmd->add_option("--ramp-c-per-min", f.chamber.ramp_c_per_min, "The chamber's ramp, deg C/min")
      ->capture_default_str()
      ->group(thermal);
  cmd->add_option("--soak-min", f.chamber.soak_min, "Each soak, min")->capture_default_str()->group(thermal);
  cmd->add_flag("--cycle", f.chamber.cycle, "--thermal: heat, then cool back (shows the hysteresis)")->group(thermal);
  f.temperatures_option =
      cmd->add_option("--temperatures", f.temperatures,
                      "Run the rate plan once at each of these soak temperatures, deg C, e.g. 0,20,40,60 (for the "
                      "scale and cross-axis against temperature)")
          ->group(thermal);
}

// plan --thermal: the session written and its instructions printed.
void write_thermal_plan(const ThermalPlanFlags& f, bool warmup_given, double warmup_s, const std::string& out) {
  ThermalPlanOptions o = f.chamber;
  if (warmup_given) o.warmup_s = warmup_s;
  const RatePlan plan = make_thermal_plan(o);
  write_plan(out, plan);
  fmt::print(summary(), "{}: thermal plan, {:.0f} s ({:.1f} h) of logging after a {:g} s warm-up\n\n{}", out,
             plan.duration_s(), plan.duration_s() / 3600, plan.warmup_s, thermal_instructions(plan));
}

}  // namespace

void add_plan(CLI::App& app) {
  struct Flags {
    std::string series = "R5";
    double max_dps = 0;       // required for a series: the library's default is not taken
    PlanTiming timing;        // --hold-s (also a procedure's pose), --warmup-s, --accel-dps2, --rest-s
    SeriesPlanOptions tests;  // --min-dps and the metrics tests' flags, with their defaults
    std::string frames, rates, out;
    std::string procedure;
    ProcedureOptions hand;  // --turn-deg, --poses, --initial-rest-s, --move-s, --turn-s, with their defaults
    ThermalPlanFlags heat;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "plan",
      "Write a rate schedule: 0 and both signs of every preferred number of a series (forward, then reverse, "
      "frame by frame), or a list of validation rates");
  cmd->add_option("--series", f->series, "Preferred-number series: R5, R10, R20 or R40")->default_val("R5");
  cmd->add_option("--max-dps", f->max_dps, "Largest rate magnitude, deg/s (the series is capped by it)");
  cmd->add_option("--min-dps", f->tests.min_dps, "Smallest nonzero rate magnitude, deg/s")->capture_default_str();
  auto* rates = cmd->add_option("--rates", f->rates,
                                "Comma-separated rates, deg/s, in order (a validation plan), e.g. -1,2,-3,30,-50,70");
  cmd->add_option("--hold-s", f->timing.hold_s,
                  "Time held at each rate, s (default 120); with --procedure, each pose (default 5 for ferraris, 3 "
                  "for multi-position)");
  cmd->add_option(
      "--frames", f->frames,
      "Comma-separated frames to rotate: outer (x), middle (y), inner (z); default outer,middle,inner for a "
      "series and outer for --rates");
  cmd->add_option("--warmup-s", f->timing.warmup_s, "Warm-up before the first step, not logged, s")
      ->capture_default_str();
  cmd->add_option("--accel-dps2", f->timing.accel_dps2, "Table acceleration for every rate change, deg/s^2")
      ->capture_default_str();
  cmd->add_option("--rest-s", f->timing.rest_s, "Stop at zero rate between steps, s")->capture_default_str();
  cmd->add_option("--out", f->out, "Plan file to write (JSON)")->required();
  const std::string tests = "Tests for gyrocal metrics (series plans)";
  cmd->add_option("--zero-hold-s", f->tests.zero_hold_s,
                  "Hold of each frame's first zero-rate step, s (bias stability needs >= 200 s for 100 s averages)")
      ->group(tests);
  cmd->add_flag("--threshold-test", f->tests.threshold_test,
                "Add the series values below --min-dps as +v, -v, 0 after the first zero step (threshold)")
      ->group(tests);
  cmd->add_option("--threshold-min-dps", f->tests.threshold_min_dps, "Smallest rate of the threshold test, deg/s")
      ->capture_default_str()
      ->group(tests);
  auto* resolution = cmd->add_option("--resolution-test", f->tests.resolution_base_dps,
                                     "Add base, base+d, base, ... at this base rate, deg/s, for the series values d "
                                     "from --resolution-min-step-dps to --resolution-max-step-dps (resolution)")
                         ->group(tests);
  cmd->add_option("--resolution-min-step-dps", f->tests.resolution_min_step_dps, "Smallest increment, deg/s")
      ->capture_default_str()
      ->group(tests);
  cmd->add_option("--resolution-max-step-dps", f->tests.resolution_max_step_dps, "Largest increment, deg/s")
      ->capture_default_str()
      ->group(tests);
  const std::string hand = "Without a rate table (--procedure)";
  cmd->add_option("--procedure", f->procedure,
                  "Write a hand-held procedure and print the operator's instructions: ferraris (six poses and three "
                  "turns) or multi-position")
      ->group(hand);
  cmd->add_option("--turn-deg", f->hand.turn_deg,
                  "ferraris: each turn, deg, signed: + is counter-clockwise seen from above (right-hand rule about "
                  "the axis pointing up)")
      ->capture_default_str()
      ->group(hand);
  cmd->add_option("--poses", f->hand.poses, "multi-position: poses after the initial rest (12 at least recommended)")
      ->capture_default_str()
      ->group(hand);
  cmd->add_option("--initial-rest-s", f->hand.initial_rest_s, "multi-position: the first rest, s (for the gyro bias)")
      ->capture_default_str()
      ->group(hand);
  cmd->add_option("--move-s", f->hand.move_s, "Each motion by hand between poses, s")
      ->capture_default_str()
      ->group(hand);
  cmd->add_option("--turn-s", f->hand.turn_s, "ferraris: each turn, s")->capture_default_str()->group(hand);
  add_thermal_plan_flags(cmd, f->heat);
  auto* hold = cmd->get_option("--hold-s");
  auto* warmup = cmd->get_option("--warmup-s");
  cmd->callback([f, rates, resolution, hold, warmup] {
    check_paths({}, {f->out});
    const bool soaks = f->heat.temperatures_option->count() > 0;
    if (f->heat.thermal) {
      if (rates->count() > 0 || f->max_dps > 0 || !f->procedure.empty() || soaks)
        throw_usage("plan --thermal: a static thermal session has no rates, procedure or --temperatures");
      write_thermal_plan(f->heat, warmup->count() > 0, f->timing.warmup_s, f->out);
      return;
    }
    if (!f->procedure.empty()) {
      if (rates->count() > 0 || f->max_dps > 0 || soaks)
        throw_usage(
            "plan --procedure: a hand-held procedure has no rates or soaks; leave out --rates, --max-dps and "
            "--temperatures");
      ProcedureOptions o = f->hand;
      o.kind = parse_procedure(f->procedure);
      o.hold_s = hold->count() > 0 ? f->timing.hold_s : 0;
      const Procedure p = make_procedure(o);
      write_procedure(f->out, p);
      fmt::print(summary(), "{}: {} procedure, {} steps, {} rests, {:.0f} s\n\n{}", f->out, to_string(p.kind),
                 p.steps.size(), p.poses(), p.duration_s(), procedure_instructions(p));
      return;
    }
    const PlanTiming timing = f->timing;  // both kinds of plan: PlanTiming's defaults unless given
    RatePlan plan;
    if (rates->count() > 0) {
      RateListPlanOptions o;
      o.rates_dps = parse_number_list(f->rates, "--rates");
      o.frames = parse_frames(f->frames.empty() ? "outer" : f->frames);
      o.timing = timing;
      if (f->tests.threshold_test || resolution->count() > 0 || f->tests.zero_hold_s > 0)
        throw_usage("plan: --threshold-test, --resolution-test and --zero-hold-s extend series plans, not --rates");
      plan = make_rate_list_plan(o);
    } else {
      if (!(f->max_dps > 0)) throw_usage("plan: give --max-dps (the largest rate, deg/s) or --rates");
      SeriesPlanOptions o = f->tests;
      o.series = parse_series(f->series);
      o.max_dps = f->max_dps;
      o.frames = parse_frames(f->frames.empty() ? "outer,middle,inner" : f->frames);
      o.timing = timing;
      if (resolution->count() > 0 && o.resolution_base_dps == 0)
        throw_usage("plan: --resolution-test needs a nonzero base rate, deg/s");
      plan = make_series_plan(o);
    }
    if (soaks)
      plan = with_soaks(plan, parse_number_list(f->heat.temperatures, "--temperatures"), f->heat.chamber.ramp_c_per_min,
                        f->heat.chamber.soak_min);
    write_plan(f->out, plan);
    std::string list;
    const Frame first = plan.steps.front().frame;
    for (const PlanStep& s : plan.steps)
      if (s.frame == first) list += fmt::format("{}{:g}", list.empty() ? "" : " ", s.rate_dps);
    fmt::print(summary(), "{}: {} plan, {} steps, {:.0f} s of logging after a {:g} s warm-up\n", f->out,
               to_string(plan.kind), plan.steps.size(), plan.duration_s(), plan.warmup_s);
    fmt::print(summary(), "rates (deg/s) per frame: {}\n", list);
    if (!plan.ambient.empty()) fmt::print(summary(), "\n{}", thermal_instructions(plan));
  });
}

}  // namespace gyrocal::cli
