#include "gyrocal/segment/segment.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/stats.hpp"

namespace gyrocal {

namespace {

std::string describe(std::size_t index, int axis, double rate_dps, double t0, double t1) {
  return fmt::format("plateau {} ({} axis, {:+g} deg/s, t = {:.2f} to {:.2f} s)", index + 1, axis_letter(axis),
                     rate_dps, t0, t1);
}

// Mean and spread of rows [a, b) of the log, leaving out saturated samples.
struct Accumulated {
  Plateau plateau;
  std::size_t saturated = 0;
};

Accumulated accumulate(const RateLog& log, std::size_t a, std::size_t b, double full_scale_dps) {
  const auto& t = log.t_s();
  const std::array<const std::vector<double>*, 3> g = {&log.raw_dps(0), &log.raw_dps(1), &log.raw_dps(2)};
  std::array<const std::vector<double>*, 3> w = {nullptr, nullptr, nullptr};
  if (log.has_true_rate()) w = {&log.true_dps(0), &log.true_dps(1), &log.true_dps(2)};
  const double limit = full_scale_dps * (1 - 1e-9) - 1e-6;
  std::array<RunningStats, 3> sg{}, sw{};
  Accumulated out;
  for (std::size_t r = a; r < b; ++r) {
    const double x = (*g[0])[r], y = (*g[1])[r], z = (*g[2])[r];
    if (std::abs(x) >= limit || std::abs(y) >= limit || std::abs(z) >= limit) {
      ++out.saturated;
      continue;
    }
    sg[0].add(x);
    sg[1].add(y);
    sg[2].add(z);
    if (w[0])
      for (int i = 0; i < 3; ++i) sw[static_cast<std::size_t>(i)].add((*w[static_cast<std::size_t>(i)])[r]);
  }
  Plateau& p = out.plateau;
  p.n = sg[0].n;
  for (int i = 0; i < 3; ++i) {
    p.raw_dps[i] = sg[static_cast<std::size_t>(i)].mean;
    p.raw_sd_dps[i] = sg[static_cast<std::size_t>(i)].sd();
    p.true_dps[i] = sw[static_cast<std::size_t>(i)].mean;
  }
  if (b > a) {
    p.t_start_s = t[a];
    p.t_end_s = t[b - 1];
  }
  return out;
}

struct Hold {
  int axis;
  double rate_dps;
  double begin_s, end_s;  // in log time, before the settle margin
};

// Turns holds into plateau rows: settle margin, saturation, sample count.
void collect(const RateLog& log,
             const std::vector<Hold>& holds,
             const SegmentOptions& o,
             bool from_plan,
             SegmentResult& result) {
  const auto& t = log.t_s();
  for (std::size_t k = 0; k < holds.size(); ++k) {
    const Hold& h = holds[k];
    const double t0 = h.begin_s + o.settle_s, t1 = h.end_s - o.settle_s;
    if (from_plan && t1 > t.back())
      throw_at(
          log.source, 0,
          fmt::format("the log ends at t = {:.2f} s but {} needs data until {:.2f} s: the log is shorter than the plan",
                      t.back(), describe(k, h.axis, h.rate_dps, t0, t1), t1));
    const std::size_t a = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), t0) - t.begin());
    const std::size_t b = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t1) - t.begin());
    Accumulated acc = accumulate(log, a, std::max(a, b), o.full_scale_dps);
    const std::string label = describe(k, h.axis, h.rate_dps, t0, t1);
    if (acc.saturated > 0) {
      if (acc.plateau.n < o.min_samples) {
        result.warnings.push_back(fmt::format("{}: {} of {} samples saturated at +-{:g} deg/s; plateau left out", label,
                                              acc.saturated, acc.saturated + acc.plateau.n, o.full_scale_dps));
        continue;
      }
      result.warnings.push_back(fmt::format("{}: {} saturated samples (|output| >= {:g} deg/s) left out of the mean",
                                            label, acc.saturated, o.full_scale_dps));
    }
    if (acc.plateau.n < o.min_samples) {
      const std::size_t line = a < t.size() ? log.line_of(a) : 0;
      throw_at(log.source, line,
               fmt::format("{} has {} samples after dropping {:g} s at each end: expected at least {}", label,
                           acc.plateau.n, o.settle_s, o.min_samples));
    }
    Plateau p = acc.plateau;
    p.axis = h.axis;
    p.rate_dps = h.rate_dps;
    if (from_plan) {
      p.true_dps = Eigen::Vector3d::Zero();
      p.true_dps[h.axis] = h.rate_dps;
    }
    result.table.rows.push_back(p);
  }
}

double sample_rate_hz(const RateLog& log) {
  const auto& t = log.t_s();
  std::vector<double> dt;
  for (std::size_t r = 1; r < std::min<std::size_t>(t.size(), 2001); ++r) dt.push_back(t[r] - t[r - 1]);
  const double d = upper_median(dt);
  if (!(d > 0)) throw_at(log.source, 0, "cannot tell the sample rate from column 't'");
  return 1.0 / d;
}

// Holds from runs of constant true rate.
std::vector<Hold> holds_from_true_rate(const RateLog& log,
                                       const RatePlan* plan,
                                       const SegmentOptions& o,
                                       SegmentResult& result) {
  const auto& t = log.t_s();
  const std::array<const std::vector<double>*, 3> w = {&log.true_dps(0), &log.true_dps(1), &log.true_dps(2)};
  const std::size_t n = t.size();
  const double dt = 1.0 / sample_rate_hz(log);
  double min_hold = o.min_hold_s;
  if (plan) {
    double shortest = plan->steps.front().hold_s;
    for (const PlanStep& s : plan->steps) shortest = std::min(shortest, s.hold_s);
    min_hold = std::min(min_hold, 0.5 * shortest);
  }
  std::vector<Hold> holds;
  std::size_t start = 0;
  for (std::size_t r = 1; r <= n; ++r) {
    bool same = r < n;
    for (int i = 0; i < 3 && same; ++i)
      same = std::abs((*w[static_cast<std::size_t>(i)])[r] - (*w[static_cast<std::size_t>(i)])[start]) <=
             o.rate_tolerance_dps;
    if (same) continue;
    if (t[r - 1] - t[start] + dt >= min_hold) {
      int axis = 0;
      double largest = 0;
      for (int i = 0; i < 3; ++i) {
        const double v = std::abs((*w[static_cast<std::size_t>(i)])[start]);
        if (v > largest) largest = v, axis = i;
      }
      const bool zero = largest <= o.rate_tolerance_dps;
      holds.push_back({zero ? -1 : axis, zero ? 0.0 : (*w[static_cast<std::size_t>(axis)])[start], t[start], t[r - 1]});
    }
    start = r;
  }
  if (holds.empty())
    throw_at(log.source, 0, fmt::format("no constant-rate run of at least {:g} s in columns wx, wy, wz", min_hold));
  if (plan) {
    if (holds.size() == plan->steps.size()) {
      for (std::size_t k = 0; k < holds.size(); ++k) {
        holds[k].axis = axis_index(plan->steps[k].frame);
        holds[k].rate_dps = plan->steps[k].rate_dps;
      }
    } else {
      result.warnings.push_back(
          fmt::format("the log has {} constant-rate runs but the plan {} steps; plateaus labelled "
                      "from the true-rate columns",
                      holds.size(), plan->steps.size()));
    }
  }
  // A zero-rate plateau belongs to the series of the next rotating frame (else the previous).
  for (std::size_t k = 0; k < holds.size(); ++k) {
    if (holds[k].axis >= 0) continue;
    int axis = -1;
    for (std::size_t j = k + 1; j < holds.size() && axis < 0; ++j) axis = holds[j].axis;
    for (std::size_t j = k; j-- > 0 && axis < 0;) axis = holds[j].axis;
    holds[k].axis = axis < 0 ? 0 : axis;
  }
  return holds;
}

// A rate change: when, on which axis it is largest, and its direction there.
struct Change {
  double t_s;
  int axis;
  int sign;
  double size_dps = 0;  // magnitude of the step (planned: the rate)
};

// Rate changes in the gyro signal: peaks of the difference between the mean output in the half
// second after and the half second before each instant.
std::vector<Change> detect_changes(const RateLog& log) {
  const auto& t = log.t_s();
  const double fs = sample_rate_hz(log);
  const std::size_t block = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(0.1 * fs)));
  const std::size_t nb = t.size() / block;
  const std::size_t half = 5;  // blocks on each side: 0.5 s
  if (nb < 2 * half + 2) return {};
  std::vector<std::array<double, 3>> mean(nb);
  for (int i = 0; i < 3; ++i) {
    const auto& g = log.raw_dps(i);
    for (std::size_t b = 0; b < nb; ++b) {
      double s = 0;
      for (std::size_t r = b * block; r < (b + 1) * block; ++r) s += g[r];
      mean[b][static_cast<std::size_t>(i)] = s / static_cast<double>(block);
    }
  }
  // Noise of a block mean from the median absolute successive difference (robust to the steps).
  double noise = 0;
  for (int i = 0; i < 3; ++i) {
    std::vector<double> d;
    d.reserve(nb);
    for (std::size_t b = 1; b < nb; ++b)
      d.push_back(std::abs(mean[b][static_cast<std::size_t>(i)] - mean[b - 1][static_cast<std::size_t>(i)]));
    noise = std::max(noise, 1.4826 * upper_median(d) / std::sqrt(2.0));
  }
  const double window_noise = noise * std::sqrt(2.0 / static_cast<double>(half));
  const double threshold = std::max(0.3, 10.0 * window_noise);
  std::vector<std::array<double, 3>> prefix(nb + 1, {0, 0, 0});
  for (std::size_t b = 0; b < nb; ++b)
    for (std::size_t i = 0; i < 3; ++i) prefix[b + 1][i] = prefix[b][i] + mean[b][i];
  std::vector<double> score(nb, 0.0);
  std::vector<std::array<double, 3>> step(nb, {0, 0, 0});
  for (std::size_t b = half; b + half <= nb; ++b) {
    double s2 = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      const double after = (prefix[b + half][i] - prefix[b][i]) / half;
      const double before = (prefix[b][i] - prefix[b - half][i]) / half;
      step[b][i] = after - before;
      s2 += step[b][i] * step[b][i];
    }
    score[b] = std::sqrt(s2);
  }
  std::vector<Change> changes;
  for (std::size_t b = half; b + half <= nb; ++b) {
    if (score[b] < threshold) continue;
    bool peak = true;
    for (std::size_t c = b - half; c <= std::min(nb - 1, b + half) && peak; ++c)
      peak = c == b || score[c] < score[b] || (score[c] == score[b] && c > b);
    if (!peak) continue;
    int axis = 0;
    for (int i = 1; i < 3; ++i)
      if (std::abs(step[b][static_cast<std::size_t>(i)]) > std::abs(step[b][static_cast<std::size_t>(axis)])) axis = i;
    changes.push_back({t[b * block], axis, step[b][static_cast<std::size_t>(axis)] > 0 ? 1 : -1, score[b]});
  }
  return changes;
}

std::vector<Hold> holds_from_plan(const RateLog& log,
                                  const RatePlan& plan,
                                  const SegmentOptions& options,
                                  SegmentResult& result) {
  std::vector<Hold> holds;
  std::vector<Change> planned;  // nominal changes at the ramp centres
  for (const PlanPhase& ph : plan_timeline(plan)) {
    const PlanStep& s = plan.steps[ph.step];
    const int axis = axis_index(s.frame);
    const int sign = s.rate_dps > 0 ? 1 : -1;
    if (ph.kind == PhaseKind::hold) holds.push_back({axis, s.rate_dps, ph.start_s, ph.end_s});
    if (s.rate_dps == 0) continue;
    const double size = std::abs(s.rate_dps);
    if (ph.kind == PhaseKind::ramp_up) planned.push_back({0.5 * (ph.start_s + ph.end_s), axis, sign, size});
    if (ph.kind == PhaseKind::ramp_down) planned.push_back({0.5 * (ph.start_s + ph.end_s), axis, -sign, size});
  }
  const std::vector<Change> detected = detect_changes(log);
  result.changes_detected = detected.size();
  result.changes_planned = planned.size();
  if (planned.empty() || detected.empty())
    throw_at(log.source, 0,
             fmt::format("cannot place the plan in the log: the plan has {} rate changes and the gyro signal shows {}; "
                         "a log without wx,wy,wz needs visible rate changes",
                         planned.size(), detected.size()));
  // Vote: the offset that lines up the most planned changes with detected ones of the same axis
  // and direction, within 1 s. Axis and direction keep a shift by one step or one frame (whose
  // timing repeats) from scoring.
  auto same_kind = [](const Change& a, const Change& b) { return a.axis == b.axis && a.sign == b.sign; };
  std::vector<double> offsets;
  offsets.reserve(planned.size() * detected.size() / 3);
  for (const Change& d : detected)
    for (const Change& p : planned)
      if (same_kind(d, p)) offsets.push_back(d.t_s - p.t_s);
  if (offsets.empty())
    throw_at(log.source, 0,
             "cannot place the plan in the log: no rate change in the gyro signal has the axis and "
             "direction of a planned one");
  std::sort(offsets.begin(), offsets.end());
  std::size_t best = 0, best_lo = 0, lo = 0;
  for (std::size_t hi = 0; hi < offsets.size(); ++hi) {
    while (offsets[hi] - offsets[lo] > 1.0) ++lo;
    if (hi - lo + 1 > best) best = hi - lo + 1, best_lo = lo;
  }
  std::vector<double> window(offsets.begin() + static_cast<long>(best_lo),
                             offsets.begin() + static_cast<long>(best_lo + best));
  const double offset0 = upper_median(window);
  // Match each planned change to the nearest detected one of its kind and fit log = offset + scale * plan.
  std::vector<std::pair<double, double>> pairs;
  std::vector<bool> explained(detected.size(), false);  // detected changes matched to a planned one
  for (const Change& p : planned) {
    const double expect = offset0 + p.t_s;
    auto nearest = detected.end();
    for (auto it = std::lower_bound(detected.begin(), detected.end(), expect - 1.0,
                                    [](const Change&c, double v) { return c.t_s < v; });
         it != detected.end() && it->t_s <= expect + 1.0; ++it)
      if (same_kind(*it, p) &&
          (nearest == detected.end() || std::abs(it->t_s - expect) < std::abs(nearest->t_s - expect)))
        nearest = it;
    if (nearest == detected.end()) continue;
    pairs.emplace_back(p.t_s, nearest->t_s);
    explained[static_cast<std::size_t>(nearest - detected.begin())] = true;
  }
  double offset = offset0, scale = 1.0;
  if (pairs.size() >= 3 && pairs.back().first - pairs.front().first > 10.0) {
    double mp = 0, md = 0;
    for (auto& [p, d] : pairs) mp += p, md += d;
    mp /= static_cast<double>(pairs.size());
    md /= static_cast<double>(pairs.size());
    double spp = 0, spd = 0;
    for (auto& [p, d] : pairs) spp += (p - mp) * (p - mp), spd += (p - mp) * (d - md);
    scale = spd / spp;
    offset = md - scale * mp;
  }
  double ss = 0;
  for (auto& [p, d] : pairs) ss += (d - offset - scale * p) * (d - offset - scale * p);
  result.changes_matched = pairs.size();
  result.alignment_rms_s = pairs.empty() ? 0 : std::sqrt(ss / static_cast<double>(pairs.size()));
  result.offset_s = offset;
  result.clock_scale = scale;
  const std::size_t needed = std::min<std::size_t>(3, planned.size());
  if (pairs.size() < needed || std::abs(scale - 1) > 0.01)
    throw_at(
        log.source, 0,
        fmt::format("cannot place the plan in the log: {} of {} planned rate changes match the {} found in the gyro "
                    "signal (clock scale {:.5f}); is this the plan the log was recorded with?",
                    pairs.size(), planned.size(), detected.size(), scale));
  // The plan must explain the log: at least half of the planned rate changes found, and at least
  // half of the large rate changes found (as large as the median planned one or larger) explained
  // by the plan. Blind or erratic low rates leave some planned changes unseen and a wandering
  // low-rate gain adds small ones, but a wrong plan, a wrong log or a clock that runs at another
  // rate fails one of the two by far.
  std::vector<double> sizes;
  for (const Change& p : planned) sizes.push_back(p.size_dps);
  const double large_dps = 0.5 * upper_median(sizes);
  std::size_t large = 0, large_explained = 0;
  for (std::size_t k = 0; k < detected.size(); ++k) {
    if (detected[k].size_dps < large_dps) continue;
    ++large;
    large_explained += explained[k];
  }
  // Planned changes past either end of the log are not counted: a log shorter than its plan is
  // reported as such when the plateaus are placed.
  const double log_begin_s = log.t_s().front(), log_end_s = log.t_s().back();
  std::size_t planned_inside = 0;
  for (const Change& p : planned) {
    const double t = offset + scale * p.t_s;
    if (t >= log_begin_s && t <= log_end_s) ++planned_inside;
  }
  const bool few_planned = pairs.size() * 2 < planned_inside;
  const bool few_explained = large_explained * 2 < large;
  if (few_planned || few_explained) {
    const double plan_span = planned.back().t_s - planned.front().t_s;
    const double log_span = detected.back().t_s - detected.front().t_s;
    const std::string cause =
        plan_span > 0 && std::abs(log_span / plan_span - 1) > 0.05
            ? fmt::format(
                  "the log's rate changes span {:.1f} s and the plan's {:.1f} s (ratio {:.3f}): a clock scale "
                  "of the log's time column, a different plan or a different log",
                  log_span, plan_span, log_span / plan_span)
            : "a different plan or a different log";
    const std::string text = fmt::format(
        "the plan explains too few of the log's rate changes: {} of {} planned changes match one found in the gyro "
        "signal, and {} of the {} changes of {:g} deg/s or more found there are planned (at least half of each must "
        "match); likely cause: {}",
        pairs.size(), planned_inside, large_explained, large, large_dps, cause);
    if (!options.accept_plan_mismatch) throw_at(log.source, 0, text + "; --accept-plan-mismatch segments anyway");
    result.warnings.push_back(text + "; segmented anyway (--accept-plan-mismatch)");
  }
  for (Hold& h : holds) {
    h.begin_s = offset + scale * h.begin_s;
    h.end_s = offset + scale * h.end_s;
  }
  return holds;
}

}  // namespace

std::string to_string(SegmentMethod method) {
  return method == SegmentMethod::true_rate ? "true-rate columns" : "plan timing matched to the gyro signal";
}

void SegmentOptions::validate() const {
  if (!(settle_s >= 0)) throw_usage("the settle margin must be >= 0 s");
  if (min_samples < 2) throw_usage("a plateau needs at least 2 samples");
  if (!(full_scale_dps > 0)) throw_usage("the full scale must be > 0 deg/s");
}

SegmentResult segment(const RateLog& log, const RatePlan* plan, const SegmentOptions& o) {
  o.validate();
  if (log.rows() < 2) throw_at(log.source, 0, "the log has fewer than 2 rows");
  SegmentResult result;
  result.table.source = log.source;
  if (log.has_true_rate()) {
    result.method = SegmentMethod::true_rate;
    collect(log, holds_from_true_rate(log, plan, o, result), o, false, result);
  } else {
    if (!plan)
      throw_at(log.source, 0, "the log has no true-rate columns (wx, wy, wz): give the plan it was recorded with");
    result.method = SegmentMethod::plan_timing;
    collect(log, holds_from_plan(log, *plan, o, result), o, true, result);
  }
  if (result.table.rows.empty()) throw_at(log.source, 0, "no plateau left after segmenting");
  return result;
}

}  // namespace gyrocal
