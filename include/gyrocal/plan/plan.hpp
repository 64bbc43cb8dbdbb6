// RatePlan: the schedule a rate table runs, step by step.
//
// The source paper's procedure (DESIGN.md section 1): for each frame in turn, outer then middle
// then inner, hold zero rate, then for each magnitude of the preferred-number series rotate
// forward for the hold time, stop, rotate in reverse, stop. The outer, middle and inner frames
// turn about the table's x, y and z axes, which the gyro's x, y, z axes are mounted along.
//
// Between steps the table ramps at accel_dps2 and rests at zero rate for rest_s; a warm-up of
// warmup_s precedes the first step and is not logged.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/core/json_fwd.hpp"
#include "gyrocal/plan/series.hpp"

namespace gyrocal {

// The longest time a plan may give any hold, rest or warm-up, and its whole duration: a year, s.
inline constexpr double kMaxPlanSeconds = 3.2e7;

enum class Frame { outer = 0, middle = 1, inner = 2 };

Frame parse_frame(const std::string& name);  // throws a usage Error
std::string to_string(Frame f);
char axis_letter(Frame f);  // 'x', 'y', 'z'
inline int axis_index(Frame f) { return static_cast<int>(f); }
std::vector<Frame> parse_frames(const std::string& comma_list);

struct PlanStep {
  Frame frame = Frame::outer;
  double rate_dps = 0;  // commanded rate about the frame's axis, deg/s
  double hold_s = 0;    // time at the commanded rate, s (ramps not included)
};

// What a plan is for: "calibration" (a series), "validation" (a rate list), "static" (the table
// at rest, a log for the noise analysis) or "thermal" (at rest while the temperature is swept).
enum class PlanKind { calibration, validation, still, thermal };
std::string to_string(PlanKind kind);

// A point of a thermal chamber's schedule: the air temperature at a log time. Between points the
// chamber ramps linearly; before the first and after the last it holds.
struct AmbientPoint {
  double t_s = 0;
  double temp_c = 0;
};
// The widest chamber range a plan may ask for, deg C (beyond every MEMS gyro's rating).
inline constexpr double kMinAmbientC = -100, kMaxAmbientC = 200;

struct RatePlan {
  PlanKind kind = PlanKind::calibration;
  std::string series;  // "R5" ... or "" for an explicit rate list
  double warmup_s = 300;
  double accel_dps2 = 100;  // table angular acceleration for every rate change, deg/s^2
  double rest_s = 5;        // stop at zero rate between steps, s
  std::vector<PlanStep> steps;
  // The chamber's schedule, in log time (the warm-up at the first point's temperature); empty
  // when the plan runs at room temperature and the device warms up by itself.
  std::vector<AmbientPoint> ambient;
  std::string source;  // the file it was read from ("" for a plan made here), for messages

  double duration_s() const;
  double ambient_c(double t_s) const;  // the chamber at log time t_s (ambient must not be empty)  // logged time:
                                       // steps, ramps and rests, warm-up excluded (plan_timeline)
};

// How long each step holds and how the table moves between steps.
struct PlanTiming {
  double hold_s = 120.0;      // time at each rate, s
  double warmup_s = 300.0;    // before the first step, not logged, s
  double accel_dps2 = 100.0;  // table acceleration for every rate change, deg/s^2
  double rest_s = 5.0;        // stop at zero rate between steps, s
  void validate() const;      // throws a usage Error naming the first time out of range
};

struct SeriesPlanOptions {
  Series series = Series::R5;
  double min_dps = 1.0;
  double max_dps = 75.0;
  std::vector<Frame> frames = {Frame::outer, Frame::middle, Frame::inner};
  PlanTiming timing{};
  double zero_hold_s = 0;  // hold of each frame's first zero-rate step (bias stability); 0: timing.hold_s
  // Threshold test (IEEE Std 528's 50 % criterion): the series values v from threshold_min_dps up
  // to below min_dps, ascending, as +v, -v, 0 after the first zero step, so that every pair lies
  // between two zero-rate references.
  bool threshold_test = false;
  double threshold_min_dps = 0.01;
  // Resolution test: after the series, base, base + d, base, ... for the series values d from
  // resolution_min_step_dps to resolution_max_step_dps, each increment between two base plateaus.
  double resolution_base_dps = 0;  // 0: no resolution test
  double resolution_min_step_dps = 0.001, resolution_max_step_dps = 1.0;
  void validate() const;  // throws a usage Error naming the first setting out of range
};

// Per frame: zero, the threshold test when asked, then +m and -m for every series magnitude m
// from min_dps up to max_dps, then the resolution test when asked.
RatePlan make_series_plan(const SeriesPlanOptions& options);

struct RateListPlanOptions {
  std::vector<double> rates_dps;
  std::vector<Frame> frames = {Frame::outer};
  PlanTiming timing;      // a rate list holds as long as a series' rates: 120 s unless set
  void validate() const;  // throws a usage Error naming the first setting out of range
};

// The listed rates in their order, for each frame (validation runs).
RatePlan make_rate_list_plan(const RateListPlanOptions& options);

// The table at rest for duration_s: one zero-rate step with no rest (a log for gyrocal allan).
RatePlan make_static_plan(double duration_s);

// A static thermal session (plan --thermal): the table at rest in a chamber that soaks at from_c,
// ramps to to_c at ramp_c_per_min, soaks there, and with cycle ramps back to from_c and soaks
// again. A self-heating warm-up on the bench is the same plan with the chamber left out.
struct ThermalPlanOptions {
  double from_c = -10;
  double to_c = 60;
  double ramp_c_per_min = 1;
  double soak_min = 30;
  bool cycle = false;
  double warmup_s = 300;  // at from_c, not logged
  void validate() const;  // a usage Error naming the flag out of range
};
RatePlan make_thermal_plan(const ThermalPlanOptions& options);

// The plan run once at each of temps_c in turn (plan --temperatures): before each run the chamber
// ramps there at ramp_c_per_min while the table rests, and soaks soak_min more. The rest before a
// run is a zero-rate step of its own, so each soak's plateaus stand apart.
RatePlan with_soaks(const RatePlan& plan, const std::vector<double>& temps_c, double ramp_c_per_min, double soak_min);

// What a person does to run a thermal plan: where the board goes, what to log, for how long.
std::string thermal_instructions(const RatePlan& plan);

Json to_json(const RatePlan& plan);
RatePlan plan_from_json(const Json& doc, const std::string& source);
RatePlan read_plan(const std::string& path);
void write_plan(const std::string& path, const RatePlan& plan);

// The table's motion through a plan, phase by phase: for each step a ramp from rest to the
// step's rate at accel_dps2, the hold, a ramp back to rest, and the rest at zero rate. Log time 0
// is the end of the warm-up. This is the one definition of a step's motion: the plan's
// duration, the simulator's commanded rate and segmentation by plan timing all read it.
enum class PhaseKind { ramp_up, hold, ramp_down, rest };
struct PlanPhase {
  std::size_t step = 0;  // index in plan.steps
  PhaseKind kind = PhaseKind::hold;
  double start_s = 0, end_s = 0;  // log time
  double start_dps = 0;           // commanded rate about the step's frame at start_s
  double slope_dps2 = 0;          // its rate of change: rate = start_dps + slope_dps2 (t - start_s)
};
std::vector<PlanPhase> plan_timeline(const RatePlan& plan);

}  // namespace gyrocal
