// gyrocal guide's session (include/gyrocal/guide/guide.hpp): the procedure's steps judged by the
// fit's static detector as the samples arrive.
#include "gyrocal/guide/guide.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <iterator>
#include <utility>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/units.hpp"

namespace gyrocal {

namespace {

constexpr const char* kAxes = "xyz";

// A share for a progress bar: 0 to 1, and 0 for what is not a number (a time that went back).
double fraction(double x) { return x > 0 ? std::min(1.0, x) : 0.0; }

// "+x up (x_p)", "-z up (z_a)"; a multi-position pose by its number.
std::string describe_pose(const ProcedureStep& step) {
  if (step.name == "initial_rest") return fmt::format("the initial rest, {:g} s in any orientation", step.duration_s);
  if (step.name.size() == 3 && (step.name[2] == 'p' || step.name[2] == 'a'))
    return fmt::format("{}{} up ({})", step.name[2] == 'p' ? '+' : '-', step.name[0], step.name);
  return fmt::format("{}, an orientation unlike the ones before", step.name);
}

std::string describe_turn(const ProcedureStep& turn) {
  return fmt::format(
      "{:g} deg about the {}{} axis that points up ({} seen from above), then put it down on the same face",
      std::abs(turn.angle_deg), turn.angle_deg < 0 ? "-" : "+", kAxes[turn.axis],
      turn.angle_deg < 0 ? "clockwise" : "counter-clockwise");
}

}  // namespace

void GuideOptions::validate() const {
  detect.validate();
  if (!(minutes >= 0) || !std::isfinite(minutes)) throw_usage("--minutes (min) must be 0 or more");
  if (!(full_scale_dps >= 0) || !std::isfinite(full_scale_dps)) throw_usage("--range-dps (deg/s) must be positive");
  if (!(detect_every_s > 0)) throw_usage("the guide's detection interval (s) must be positive");
  if (mode == GuideMode::procedure) {
    if (procedure.steps.empty() || procedure.steps.front().kind != StepKind::rest)
      throw_usage("guide: the procedure must begin with a rest");
  }
}

GuideSession::GuideSession(GuideOptions options) : o_(std::move(options)) {
  o_.validate();
  if (o_.full_scale_dps > 0) full_scale_dps_ = o_.full_scale_dps;
  log_.source = "the session";
  for (const char* name : {"t", "gx", "gy", "gz"}) log_.add_column(name);
  view_.title = o_.mode == GuideMode::procedure
                    ? fmt::format("{} session: {} rests", to_string(o_.procedure.kind), o_.procedure.poses())
                : o_.mode == GuideMode::static_log ? "static session (for allan)"
                                                   : "thermal session";
  view_.instruction = o_.mode == GuideMode::procedure
                          ? "PUT IT DOWN: " + describe_pose(o_.procedure.steps.front()) + ", and hold still"
                          : "LEAVE IT STILL";
}

void GuideSession::declare(const std::vector<std::string>& declarations) {
  if (o_.full_scale_dps > 0) return;
  for (const std::string& d : declarations)
    if (d.rfind("fs_dps=", 0) == 0) {
      const double v = std::strtod(d.c_str() + 7, nullptr);
      if (v > 0 && std::isfinite(v)) {
        full_scale_dps_ = v;
        declared_scale_ = true;
      }
    }
}

double GuideSession::needed_s(std::size_t step) const {
  const StaticOptions& d = o_.detect;
  const double duration = step < o_.procedure.steps.size() ? o_.procedure.steps[step].duration_s : 0;
  return std::max(d.min_static_s, duration - (d.window_s + 2 * d.edge_s + 0.3));
}

void GuideSession::say(double t, bool warning, std::string text) {
  messages_.push_back({t, warning, std::move(text)});
  if (warning) redone_ = true;
}

std::vector<GuideMessage> GuideSession::take_messages() { return std::exchange(messages_, {}); }

void GuideSession::add(double t_s, const LiveSample& s) {
  if (log_.rows() == 0) {
    if (s.has_accel)
      for (const char* name : {"ax", "ay", "az"}) log_.add_column(name);
    if (std::isfinite(s.temp_c)) log_.add_column("temp");
    if (o_.mode == GuideMode::procedure && !s.has_accel)
      refusal_ =
          "the stream has no accelerometer: a calibration without a rate table needs ax,ay,az (the gyrocal sketch "
          "sends them)";
    if (o_.mode == GuideMode::thermal && !std::isfinite(s.temp_c))
      refusal_ = "the stream has no temperature: a thermal session needs it";
    view_.has_accel = s.has_accel;
    view_.has_temp = std::isfinite(s.temp_c);
    temp_min_c_ = temp_max_c_ = s.temp_c;
  }
  log_.columns[0].push_back(t_s);
  for (int i = 0; i < 3; ++i) log_.columns[1 + i].push_back(s.gyro_dps[i]);
  if (view_.has_accel)
    for (int i = 0; i < 3; ++i) log_.columns[4 + i].push_back(s.accel_mps2[i]);
  if (view_.has_temp) log_.columns.back().push_back(s.temp_c);
  view_.t_s = t_s;
  view_.gyro_dps = s.gyro_dps;
  view_.accel_mps2 = s.accel_mps2;
  view_.temp_c = s.temp_c;
  if (finished_ || !refusal_.empty()) return;
  if (o_.mode != GuideMode::procedure) {
    add_untimed(t_s, s);
    return;
  }
  const double peak = s.gyro_dps.cwiseAbs().maxCoeff();
  if (peak >= o_.saturated_fraction * full_scale_dps_ && !saturated_now_) {
    saturated_now_ = true;  // said once a motion; the step is asked again when the next rest is judged
    say(t_s, true,
        fmt::format("saturated now: {:.0f} deg/s, at the gyro's full scale; finish the motion more slowly", peak));
  }
  if (t_s >= next_detect_s_) {
    next_detect_s_ = t_s + o_.detect_every_s;
    detect();
    update_view_procedure();
  }
}

void GuideSession::detect() {
  StaticDetection d;
  try {
    d = detect_static(log_, o_.detect);
  } catch (const Error&) {
    return;  // too few samples yet
  }
  if (!(d.sample_rate_hz > 0)) return;
  const std::size_t rows = log_.rows();
  const auto tail =
      static_cast<std::size_t>(std::ceil((o_.detect.window_s / 2 + o_.detect.edge_s) * d.sample_rate_hz)) + 2;
  current_.reset();
  for (const StaticInterval& interval : d.intervals) {
    const bool ongoing = interval.last + tail >= rows - 1;
    if (ongoing) current_ = interval;
    if (interval.first < judged_ || finished_) continue;
    judge(interval, ongoing);
  }
  view_.still = current_.has_value();
  if (view_.still) saturated_now_ = false;
}

void GuideSession::judge(const StaticInterval& interval, bool ongoing) {
  if (next_ >= o_.procedure.steps.size()) return;
  const double still_s = interval.end_s - interval.start_s;
  if (still_s >= needed_s(next_)) {
    (void)accept_rest(interval);
    judged_ = interval.last + 1;
    return;
  }
  if (ongoing) return;
  judged_ = interval.last + 1;
  if (still_s >= o_.detect.min_static_s)
    say(interval.end_s, true,
        fmt::format("the rest lasted {:.1f} s; {:.1f} s are needed: hold {} again", still_s, needed_s(next_),
                    describe_pose(o_.procedure.steps[next_])));
}

std::optional<double> GuideSession::saturated_between(std::size_t first, std::size_t last) const {
  double peak = 0;
  for (int i = 0; i < 3; ++i) {
    const std::vector<double>& g = log_.raw_dps(i);
    for (std::size_t r = first; r <= last && r < g.size(); ++r) peak = std::max(peak, std::abs(g[r]));
  }
  if (peak >= o_.saturated_fraction * full_scale_dps_) return peak;
  return std::nullopt;
}

double GuideSession::turn_angle_deg(std::size_t axis, const StaticInterval& before, std::size_t last_row) const {
  const std::vector<double>& t = log_.t_s();
  const std::vector<double>& g = log_.raw_dps(static_cast<int>(axis));
  const double bias = before.gyro_mean_dps[static_cast<Eigen::Index>(axis)];
  double angle = 0;
  for (std::size_t r = before.last + 1; r <= last_row && r < t.size(); ++r) angle += (g[r] - bias) * (t[r] - t[r - 1]);
  return angle;
}

void GuideSession::advance_to_rest() {
  ++next_;
  while (next_ < o_.procedure.steps.size() && o_.procedure.steps[next_].kind != StepKind::rest) ++next_;
}

// The rest `interval` for step next_: accepted, or a warning and the step asked again.
bool GuideSession::accept_rest(const StaticInterval& interval) {
  const std::vector<ProcedureStep>& steps = o_.procedure.steps;
  const ProcedureStep& step = steps[next_];
  const bool ferraris = o_.procedure.kind == ProcedureKind::ferraris;
  const bool after_turn =
      next_ >= 2 && steps[next_ - 1].kind == StepKind::turn && !accepted_.empty() && accepted_.back().step == next_ - 2;
  const double t = interval.end_s;
  const double still_s = interval.end_s - interval.start_s;
  const std::string face = face_name(interval.accel_mean_mps2);
  if (ferraris && face != step.name) {
    say(t, true,
        fmt::format("this is {}; the step is {}: {}", face.empty() ? "no face (tilted over 30 deg)" : face + " up",
                    step.name,
                    after_turn ? "the turn ends on the face it began on; turn again from " + step.name
                               : "put it down with " + describe_pose(step)));
    return false;
  }
  if (!accepted_.empty()) {
    if (const std::optional<double> peak = saturated_between(accepted_.back().interval.last + 1, interval.first)) {
      say(t, true,
          fmt::format("the motion reached {:.0f} deg/s, the gyro's full scale of {:g} deg/s{}: the fit would leave it "
                      "out; {}",
                      *peak, full_scale_dps_, declared_scale_ ? " (the stream's fs_dps)" : "",
                      after_turn ? "turn again, more slowly" : "lift it and put it down again, more slowly"));
      if (after_turn) accepted_.back().interval = interval;  // the same face: the turn's start again
      return false;
    }
  }
  if (after_turn) {
    const ProcedureStep& turn = steps[next_ - 1];
    const double angle = turn_angle_deg(static_cast<std::size_t>(turn.axis), accepted_.back().interval, interval.first);
    const double want = std::abs(turn.angle_deg);
    if (std::abs(std::abs(angle) - want) > o_.turn_tolerance * want) {
      say(t, true,
          fmt::format("the turn went {:.0f} deg, not {:g}: turn again, {}", std::abs(angle), want,
                      describe_turn(turn)));
      accepted_.back().interval = interval;
      return false;
    }
  }
  if (!ferraris && step.name != "initial_rest") {
    const Eigen::Vector3d up = interval.accel_mean_mps2.normalized();
    for (const Accepted& a : accepted_)
      if (a.step > 0 && up.dot(a.interval.accel_mean_mps2.normalized()) > std::cos(10 * kDegToRad)) {
        say(t, true,
            fmt::format("{} is within 10 deg of {}: a pose unlike the others calibrates more", step.name,
                        steps[a.step].name));
        break;
      }
  }
  accepted_.push_back({next_, interval});
  advance_to_rest();
  const std::string done = fmt::format("{}: still {:.1f} s, done", describe_pose(step), still_s);
  if (next_ >= steps.size()) {
    finished_ = true;
    say(t, false, done + "; the last step");
  } else {
    say(t, false, done + "; " + what_next());
  }
  return true;
}

std::string GuideSession::what_next() const {
  const std::vector<ProcedureStep>& steps = o_.procedure.steps;
  if (next_ >= steps.size()) return "the session is complete";
  if (steps[next_ - 1].kind == StepKind::turn) return "now turn it " + describe_turn(steps[next_ - 1]);
  return "now move it to " + describe_pose(steps[next_]) + " and hold still";
}

void GuideSession::update_view_procedure() {
  const std::vector<ProcedureStep>& steps = o_.procedure.steps;
  std::size_t rests = 0, turns = 0, rests_done = accepted_.size(), turns_done = 0;
  for (const ProcedureStep& s : steps) (s.kind == StepKind::rest ? rests : turns) += s.kind != StepKind::move ? 1 : 0;
  for (const Accepted& a : accepted_)
    if (a.step >= 1 && steps[a.step - 1].kind == StepKind::turn) ++turns_done;
  view_.tally = fmt::format("rests {} of {}", rests_done, rests);
  if (turns > 0) view_.tally += fmt::format(", turns {} of {}", turns_done, turns);
  view_.progress = 0;
  view_.progress_text.clear();
  if (finished_) {
    view_.title = fmt::format("{} session: done", to_string(o_.procedure.kind));
    view_.instruction = "DONE: every step is recorded";
    view_.progress = 1;
    return;
  }
  view_.title = fmt::format("{} session: step {} of {}", to_string(o_.procedure.kind), next_ + 1, steps.size());
  const ProcedureStep& step = steps[next_];
  const bool turning =
      next_ >= 2 && steps[next_ - 1].kind == StepKind::turn && !accepted_.empty() && accepted_.back().step == next_ - 2;
  if (current_ && current_->first >= judged_) {
    const double still_s = current_->end_s - current_->start_s;
    view_.instruction = "HOLD STILL: " + describe_pose(step);
    view_.progress = fraction(still_s / needed_s(next_));
    view_.progress_text = fmt::format("{:.1f} of {:.1f} s still", still_s, needed_s(next_));
  } else if (turning) {
    const ProcedureStep& turn = steps[next_ - 1];
    const double angle =
        turn_angle_deg(static_cast<std::size_t>(turn.axis), accepted_.back().interval, log_.rows() - 1);
    view_.instruction = "TURN: " + describe_turn(turn);
    view_.progress = fraction(std::abs(angle) / std::abs(turn.angle_deg));
    view_.progress_text = fmt::format("{:.0f} of {:g} deg", std::abs(angle), std::abs(turn.angle_deg));
  } else if (accepted_.empty()) {
    view_.instruction = "PUT IT DOWN: " + describe_pose(step) + ", and hold still";
  } else {
    view_.instruction = "MOVE: to " + describe_pose(step) + ", and hold still";
  }
}

// Static and thermal sessions: the length, and a warning when a 1 s block moves.
void GuideSession::add_untimed(double t_s, const LiveSample& s) {
  if (block_.n == 0) block_start_s_ = t_s;
  ++block_.n;
  block_.sum += s.gyro_dps;
  block_.sum_sq += s.gyro_dps.cwiseAbs2();
  if (std::isfinite(s.temp_c)) {
    temp_min_c_ = std::min(temp_min_c_, s.temp_c);
    temp_max_c_ = std::max(temp_max_c_, s.temp_c);
  }
  if (t_s - block_start_s_ >= 1.0 && block_.n >= 2) {
    const auto n = static_cast<double>(block_.n);
    const Eigen::Vector3d mean = block_.sum / n;
    const double var = ((block_.sum_sq - n * mean.cwiseAbs2()) / (n - 1)).sum();
    bool moved = false;
    if (rest_var_.size() >= 5) {
      std::vector<double> sorted = rest_var_;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
      const double ref = sorted[sorted.size() / 2];
      moved = var > o_.detect.threshold * ref ||
              (last_mean_dps_ && (mean - *last_mean_dps_).cwiseAbs().maxCoeff() > o_.detect.max_rate_dps);
      if (moved && !moving_)
        say(t_s, true,
            fmt::format("the sensor moved at {:.1f} s (gyro variance {:.1f} times the rest's): {} needs it still; "
                        "that stretch is in the log",
                        block_start_s_, var / ref, o_.mode == GuideMode::static_log ? "allan" : "the thermal fit"));
    }
    if (!moved && rest_var_.size() < 10) rest_var_.push_back(var);
    moving_ = moved;
    if (!moved) last_mean_dps_ = mean;
    view_.still = !moved;
    if (std::isfinite(s.temp_c)) {
      temp_history_.emplace_back(t_s, s.temp_c);
      while (temp_history_.size() > 2 && temp_history_[1].first < t_s - 61) temp_history_.erase(temp_history_.begin());
    }
    block_ = {};
  }
  const double length_s = o_.minutes * 60;
  view_.progress = length_s > 0 ? fraction(t_s / length_s) : 0;
  view_.progress_text = length_s > 0 ? fmt::format("{:.1f} of {:g} min", t_s / 60, o_.minutes)
                                     : fmt::format("{:.1f} min (q ends it)", t_s / 60);
  if (o_.mode == GuideMode::thermal && !temp_history_.empty()) {
    auto from =
        std::find_if(temp_history_.begin(), temp_history_.end(), [&](const auto& p) { return p.first >= t_s - 61; });
    if (from == temp_history_.end()) from = std::prev(from);  // the time jumped: the latest
    const auto& [t0, c0] = *from;
    const double rate = t_s - t0 > 10 ? (s.temp_c - c0) / (t_s - t0) * 60 : 0;
    view_.tally = fmt::format("temperature {:.2f} C, span {:.2f} to {:.2f} C, {:+.2f} C/min", s.temp_c, temp_min_c_,
                              temp_max_c_, rate);
  } else {
    view_.tally = moving_ ? "moving" : "still";
  }
  if (length_s > 0 && t_s >= length_s) {
    finished_ = true;
    say(t_s, false, fmt::format("{:g} min recorded: the session is complete", o_.minutes));
  }
}

Parts GuideSession::parts() const {
  // The final detection's bounds of each accepted rest (at acceptance it was still going on).
  StaticDetection d;
  try {
    d = detect_static(log_, o_.detect);
  } catch (const Error&) {
  }
  const auto final_bounds = [&d](const StaticInterval& at) {
    for (const StaticInterval& i : d.intervals)
      if (i.first <= at.last && i.last >= at.first) return std::make_pair(i.first, i.last);
    return std::make_pair(at.first, at.last);
  };
  Parts parts;
  const std::vector<ProcedureStep>& steps = o_.procedure.steps;
  const bool ferraris = o_.procedure.kind == ProcedureKind::ferraris;
  for (std::size_t k = 0; k < accepted_.size(); ++k) {
    const Accepted& a = accepted_[k];
    const std::string& name = steps[a.step].name;
    const bool after_turn = a.step >= 1 && steps[a.step - 1].kind == StepKind::turn;
    const std::pair<std::size_t, std::size_t> rows = final_bounds(a.interval);
    if (after_turn && k > 0) {
      // The rows between the rests; none when the final detection has joined the two rests (a
      // "turn" too small to part them), which leaves the turn out for the fit to name.
      const std::pair<std::size_t, std::size_t> before = final_bounds(accepted_[k - 1].interval);
      if (before.second + 2 < rows.first)
        parts.emplace_back(steps[a.step - 1].name, std::make_pair(before.second + 1, rows.first - 1));
    }
    if (ferraris && std::any_of(parts.begin(), parts.end(), [&](const auto& p) { return p.first == name; })) continue;
    parts.emplace_back(name, rows);
  }
  return parts;
}

}  // namespace gyrocal
