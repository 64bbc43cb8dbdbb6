#include "plan_alignment.hpp"

#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/stats.hpp"

namespace gyrocal::internal {

namespace {

// The fitted clock may run off the plan's by this fraction at the most.
constexpr double kMaxClockScaleError = 0.01;
// A clock scale is fitted only to matches that span this long; shorter, the offset alone.
constexpr double kMinClockFitSpanS = 10.0;
// A detected change counts as large from this fraction of the median planned change up.
constexpr double kLargeChangeFraction = 0.5;
// Plan and log spans of changes further apart than this ratio name a clock scale as the cause.
constexpr double kSpanRatioTolerance = 0.05;

bool same_kind(const Change& a, const Change& b) { return a.axis == b.axis && a.sign == b.sign; }

// The plan must explain the log: at least half of the planned rate changes found, and at least
// half of the large rate changes found explained by the plan. Blind or erratic low rates leave
// some planned changes unseen and a wandering low-rate gain adds small ones, but a wrong plan, a
// wrong log or a clock that runs at another rate fails one of the two by far. Planned changes past
// either end of the log are not counted: a log shorter than its plan is reported as such when the
// plateaus are placed.
void check_plan_explains_log(const std::vector<Change>& planned,
                             const std::vector<Change>& detected,
                             const ClockFit& fit,
                             double log_begin_s,
                             double log_end_s,
                             const SegmentOptions& options,
                             const std::string& source,
                             SegmentResult& result) {
  std::vector<double> sizes;
  for (const Change& p : planned) sizes.push_back(p.size_dps);
  const double large_dps = kLargeChangeFraction * upper_median(sizes);
  std::size_t large = 0, large_explained = 0;
  for (std::size_t k = 0; k < detected.size(); ++k) {
    if (detected[k].size_dps < large_dps) continue;
    ++large;
    large_explained += fit.explained[k];
  }
  std::size_t planned_inside = 0;
  for (const Change& p : planned) {
    const double t = fit.offset_s + fit.scale * p.t_s;
    if (t >= log_begin_s && t <= log_end_s) ++planned_inside;
  }
  const bool few_planned = fit.matched * 2 < planned_inside;
  const bool few_explained = large_explained * 2 < large;
  if (!few_planned && !few_explained) return;
  const double plan_span = planned.back().t_s - planned.front().t_s;
  const double log_span = detected.back().t_s - detected.front().t_s;
  const std::string cause =
      plan_span > 0 && std::abs(log_span / plan_span - 1) > kSpanRatioTolerance
          ? fmt::format(
                "the log's rate changes span {:.1f} s and the plan's {:.1f} s (ratio {:.3f}): a clock scale "
                "of the log's time column, a different plan or a different log",
                log_span, plan_span, log_span / plan_span)
          : "a different plan or a different log";
  const std::string text = fmt::format(
      "the plan explains too few of the log's rate changes: {} of {} planned changes match one found in the gyro "
      "signal, and {} of the {} changes of {:g} deg/s or more found there are planned (at least half of each must "
      "match); likely cause: {}",
      fit.matched, planned_inside, large_explained, large, large_dps, cause);
  if (!options.accept_plan_mismatch) throw_at(source, 0, text + "; --accept-plan-mismatch segments anyway");
  result.warnings.push_back(text + "; segmented anyway (--accept-plan-mismatch)");
}

}  // namespace

PlannedChanges planned_changes(const RatePlan& plan) {
  PlannedChanges out;
  for (const PlanPhase& ph : plan_timeline(plan)) {
    const PlanStep& s = plan.steps[ph.step];
    const int axis = axis_index(s.frame);
    const int sign = s.rate_dps > 0 ? 1 : -1;
    if (ph.kind == PhaseKind::hold) out.holds.push_back({axis, s.rate_dps, ph.start_s, ph.end_s});
    if (s.rate_dps == 0) continue;
    const double size = std::abs(s.rate_dps);
    if (ph.kind == PhaseKind::ramp_up) out.changes.push_back({0.5 * (ph.start_s + ph.end_s), axis, sign, size});
    if (ph.kind == PhaseKind::ramp_down) out.changes.push_back({0.5 * (ph.start_s + ph.end_s), axis, -sign, size});
  }
  return out;
}

// Axis and direction keep a shift by one step or one frame (whose timing repeats) from scoring.
double vote_offset(const std::vector<Change>& planned, const std::vector<Change>& detected, const std::string& source) {
  std::vector<double> offsets;
  offsets.reserve(planned.size() * detected.size() / 3);
  for (const Change& d : detected)
    for (const Change& p : planned)
      if (same_kind(d, p)) offsets.push_back(d.t_s - p.t_s);
  if (offsets.empty())
    throw_at(source, 0,
             "cannot place the plan in the log: no rate change in the gyro signal has the axis and "
             "direction of a planned one");
  std::sort(offsets.begin(), offsets.end());
  std::size_t best = 0, best_lo = 0, lo = 0;
  for (std::size_t hi = 0; hi < offsets.size(); ++hi) {
    while (offsets[hi] - offsets[lo] > kMatchWindowS) ++lo;
    if (hi - lo + 1 > best) best = hi - lo + 1, best_lo = lo;
  }
  return upper_median(std::vector<double>(offsets.begin() + static_cast<long>(best_lo),
                                          offsets.begin() + static_cast<long>(best_lo + best)));
}

ClockFit fit_clock(const std::vector<Change>& planned, const std::vector<Change>& detected, double offset0) {
  ClockFit fit;
  fit.explained.assign(detected.size(), false);
  std::vector<double> plan_t, log_t;
  for (const Change& p : planned) {
    const double expect = offset0 + p.t_s;
    auto nearest = detected.end();
    for (auto it = std::lower_bound(detected.begin(), detected.end(), expect - kMatchWindowS,
                                    [](const Change&c, double v) { return c.t_s < v; });
         it != detected.end() && it->t_s <= expect + kMatchWindowS; ++it)
      if (same_kind(*it, p) &&
          (nearest == detected.end() || std::abs(it->t_s - expect) < std::abs(nearest->t_s - expect)))
        nearest = it;
    if (nearest == detected.end()) continue;
    plan_t.push_back(p.t_s);
    log_t.push_back(nearest->t_s);
    fit.explained[static_cast<std::size_t>(nearest - detected.begin())] = true;
  }
  fit.offset_s = offset0;
  if (plan_t.size() >= 3 && plan_t.back() - plan_t.front() > kMinClockFitSpanS) {
    const Regression g = regress(plan_t, log_t);
    fit.scale = g.slope;
    fit.offset_s = g.offset;
  }
  double ss = 0;
  for (std::size_t i = 0; i < plan_t.size(); ++i) {
    const double r = log_t[i] - fit.offset_s - fit.scale * plan_t[i];
    ss += r * r;
  }
  fit.matched = plan_t.size();
  fit.rms_s = plan_t.empty() ? 0 : std::sqrt(ss / static_cast<double>(plan_t.size()));
  return fit;
}

std::vector<Hold> align_plan(const RatePlan& plan,
                             ChangeDetector& detector,
                             const SegmentOptions& options,
                             const std::string& source,
                             SegmentResult& result) {
  PlannedChanges planned = planned_changes(plan);
  const std::vector<Change> detected = detector.finish();
  result.changes_detected = detected.size();
  result.changes_planned = planned.changes.size();
  if (planned.changes.empty() || detected.empty())
    throw_at(source, 0,
             fmt::format("cannot place the plan in the log: the plan has {} rate changes and the gyro signal shows {}; "
                         "a log without wx,wy,wz needs visible rate changes",
                         planned.changes.size(), detected.size()));
  const ClockFit fit = fit_clock(planned.changes, detected, vote_offset(planned.changes, detected, source));
  result.changes_matched = fit.matched;
  result.alignment_rms_s = fit.rms_s;
  result.offset_s = fit.offset_s;
  result.clock_scale = fit.scale;
  const std::size_t needed = std::min<std::size_t>(3, planned.changes.size());
  if (fit.matched < needed || std::abs(fit.scale - 1) > kMaxClockScaleError)
    throw_at(source, 0,
             fmt::format("cannot place the plan in the log: {} of {} planned rate changes match the {} found in the "
                         "gyro signal (clock scale {:.5f}); is this the plan the log was recorded with?",
                         fit.matched, planned.changes.size(), detected.size(), fit.scale));
  check_plan_explains_log(planned.changes, detected, fit, detector.begin_s, detector.end_s, options, source, result);
  for (Hold& h : planned.holds) {
    h.begin_s = fit.offset_s + fit.scale * h.begin_s;
    h.end_s = fit.offset_s + fit.scale * h.end_s;
  }
  return planned.holds;
}

}  // namespace gyrocal::internal
