#include "gyrocal/evaluate/metrics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <map>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/core/units.hpp"

namespace gyrocal {

namespace {

struct Point {
  std::size_t row;  // index among the axis' plateaus, in table order
  double x, y;      // true rate and mean output on the axis, deg/s
  double rate;      // commanded rate
};

// Least squares y = A c; empty when A has too few independent rows.
std::optional<Eigen::VectorXd> solve(const Eigen::MatrixXd& A, const Eigen::VectorXd& y) {
  if (A.rows() < A.cols()) return std::nullopt;
  const LsqSolution lsq = least_squares(A, y, LsqMethod::qr, -1);
  if (!lsq.full_rank()) return std::nullopt;
  return Eigen::VectorXd(lsq.x.col(0));
}

std::optional<Eigen::Vector2d> line(const std::vector<Point>& pts) {
  Eigen::MatrixXd A(static_cast<long>(pts.size()), 2);
  Eigen::VectorXd y(static_cast<long>(pts.size()));
  for (std::size_t k = 0; k < pts.size(); ++k) {
    A(static_cast<long>(k), 0) = 1;
    A(static_cast<long>(k), 1) = pts[k].x;
    y[static_cast<long>(k)] = pts[k].y;
  }
  const auto c = solve(A, y);
  if (!c) return std::nullopt;
  return Eigen::Vector2d((*c)[0], (*c)[1]);
}

// Mean (x, y) of the reference plateaus nearest before and after row k (those matching is_ref).
template <class Pred>
std::optional<std::pair<double, double>> reference(const std::vector<Point>& pts, std::size_t k, Pred is_ref) {
  double sx = 0, sy = 0;
  int n = 0;
  for (std::size_t j = k; j-- > 0;)
    if (is_ref(pts[j])) {
      sx += pts[j].x, sy += pts[j].y, ++n;
      break;
    }
  for (std::size_t j = k + 1; j < pts.size(); ++j)
    if (is_ref(pts[j])) {
      sx += pts[j].x, sy += pts[j].y, ++n;
      break;
    }
  if (n == 0) return std::nullopt;
  return std::make_pair(sx / n, sy / n);
}

// The smallest tested value for which it and every larger one pass; NaN when the largest fails.
struct Onset {
  double value = NAN;
  bool upper_bound = false;
  std::vector<double> failing;
};
Onset onset(std::vector<std::pair<double, bool>> tested) {  // (|value|, passes)
  Onset o;
  if (tested.empty()) return o;
  std::sort(tested.begin(), tested.end());
  std::size_t first = tested.size();
  while (first > 0 && tested[first - 1].second) --first;
  if (first < tested.size()) {
    o.value = tested[first].first;
    o.upper_bound = first == 0;
  }
  for (const auto& [v, pass] : tested)
    if (!pass) o.failing.push_back(v);
  return o;
}

StabilityFigure stability(const RateLog& log, int axis, double t0, double t1, double window_s, double scale) {
  StabilityFigure f;
  f.window_s = window_s;
  const auto& t = log.t_s();
  const auto& g = log.raw_dps(axis);
  const std::size_t windows = static_cast<std::size_t>(std::floor((t1 - t0) / window_s + 1e-9));
  std::vector<double> sum(windows, 0.0), count(windows, 0.0);
  const auto begin = std::lower_bound(t.begin(), t.end(), t0) - t.begin();
  for (std::size_t r = static_cast<std::size_t>(begin); r < t.size() && t[r] <= t1; ++r) {
    const std::size_t w = static_cast<std::size_t>((t[r] - t0) / window_s);
    if (w < windows) sum[w] += g[r], count[w] += 1;
  }
  std::vector<double> means;
  for (std::size_t w = 0; w < windows; ++w)
    if (count[w] > 0) means.push_back(sum[w] / count[w]);
  f.averages = means.size();
  if (means.size() < 2) return f;
  double m = 0;
  for (double v : means) m += v;
  m /= static_cast<double>(means.size());
  double ss = 0;
  for (double v : means) ss += (v - m) * (v - m);
  f.sigma_dph = std::sqrt(ss / static_cast<double>(means.size() - 1)) / std::abs(scale) * kDphPerDps;
  return f;
}

}  // namespace

void MetricsOptions::validate() const {
  if (!(criterion > 0 && criterion < 1)) throw_usage("the threshold criterion must be between 0 and 1");
}

namespace {

using Notes = std::vector<std::string>;

bool is_zero(const Point& q) { return q.rate == 0; }

// The resolution test in an axis' plateaus: its base rate (given, or the nonzero rate repeated
// most when 3 times or more) and which plateaus are its increments.
struct ResolutionTest {
  std::optional<double> base;
  double max_step_dps = 1.0;
  bool is_base(const Point& q) const { return base && q.rate == *base; }
  bool is_step(const Point& q) const {
    if (!base) return false;
    const double d = (q.rate - *base) * (*base < 0 ? -1.0 : 1.0);
    return d > 0 && d <= max_step_dps + 1e-12;
  }
};

ResolutionTest resolution_base(const std::vector<Point>& P, const MetricsOptions& o) {
  ResolutionTest test;
  test.max_step_dps = o.resolution_max_step_dps;
  test.base = o.resolution_base_dps;
  if (!test.base) {
    std::map<double, int> count;
    for (const Point& q : P)
      if (!is_zero(q)) ++count[q.rate];
    int best = 0;
    double most = 0;
    for (const auto& [r, c] : count)
      if (c > best) best = c, most = r;
    if (best >= 3) test.base = most;
  }
  return test;
}

// The plateaus that may enter the line fit: the resolution test's increments stay out, and so do
// all its base plateaus but the first, so that the many repeats do not weigh the fit.
std::vector<bool> line_candidates(const std::vector<Point>& P, const ResolutionTest& test) {
  std::vector<bool> candidate(P.size(), true);
  bool seen_base = false;
  for (std::size_t k = 0; k < P.size(); ++k) {
    if (test.is_step(P[k])) candidate[k] = false;
    if (test.is_base(P[k])) {
      candidate[k] = !seen_base;
      seen_base = true;
    }
  }
  return candidate;
}

// The line through the sensed plateaus and the threshold on each side (IEEE Std 528's criterion
// against the zero-rate references around each plateau), found together: start from the upper
// half of the rotating plateaus, then alternate fit and threshold until the fitted set stays the
// same.
struct ThresholdFit {
  Eigen::Vector2d line{NAN, NAN};  // output = line[0] + line[1] input
  Onset pos, neg;
  std::vector<bool> in_fit;
};

ThresholdFit fit_with_threshold(const std::vector<Point>& P, const std::vector<bool>& candidate, double criterion) {
  ThresholdFit f;
  std::vector<bool>& in_fit = f.in_fit;
  std::vector<double> mags;
  for (std::size_t k = 0; k < P.size(); ++k)
    if (candidate[k] && !is_zero(P[k])) mags.push_back(std::abs(P[k].x));
  std::sort(mags.begin(), mags.end());
  const double upper = mags[mags.size() / 2];
  in_fit.assign(P.size(), false);
  for (std::size_t k = 0; k < P.size(); ++k) in_fit[k] = candidate[k] && (is_zero(P[k]) || std::abs(P[k].x) >= upper);
  for (int iteration = 0; iteration < 20; ++iteration) {
    std::vector<Point> fit;
    for (std::size_t k = 0; k < P.size(); ++k)
      if (in_fit[k]) fit.push_back(P[k]);
    const auto c = line(fit);
    if (!c) break;
    f.line = *c;
    std::vector<std::pair<double, bool>> tp, tn;
    for (std::size_t k = 0; k < P.size(); ++k) {
      if (is_zero(P[k]) || !candidate[k]) continue;
      const auto ref = reference(P, k, is_zero);
      const double expected = f.line[1] * (P[k].x - ref->first);
      const bool pass = reaches_fraction(P[k].y - ref->second, expected, criterion);
      (P[k].x > 0 ? tp : tn).emplace_back(std::abs(P[k].x), pass);
    }
    f.pos = onset(tp);
    f.neg = onset(tn);
    std::vector<bool> next(P.size(), false);
    for (std::size_t k = 0; k < P.size(); ++k) {
      if (!candidate[k]) continue;
      if (is_zero(P[k])) {
        next[k] = true;
      } else {
        const double th = P[k].x > 0 ? f.pos.value : f.neg.value;
        next[k] = std::isfinite(th) && std::abs(P[k].x) >= th;
      }
    }
    if (next == in_fit) break;
    in_fit = next;
  }
  return f;
}

// Scale factor, fitted bias, threshold and the inputs not sensed.
void threshold_figures(AxisMetrics& a, const ThresholdFit& f, double criterion, Notes& notes) {
  const double K = f.line[1];
  a.scale_factor = K;
  a.bias_fit_dps = f.line[0] / K;
  a.threshold_pos_dps = f.pos.value;
  a.threshold_neg_dps = f.neg.value;
  a.threshold_dps = std::max(f.pos.value, f.neg.value);
  if (std::isnan(f.pos.value) || std::isnan(f.neg.value)) a.threshold_dps = NAN;
  a.threshold_upper_bound = f.pos.upper_bound && f.neg.upper_bound;
  for (double v : f.pos.failing) a.not_sensed_dps.push_back(v);
  for (double v : f.neg.failing) a.not_sensed_dps.push_back(-v);
  std::sort(a.not_sensed_dps.begin(), a.not_sensed_dps.end());
  if (std::isnan(a.threshold_dps))
    notes.push_back(fmt::format("{} axis: the largest rate tested on one side fails the {:g} % criterion; no threshold",
                                axis_letter(a.axis), 100 * criterion));
}

// Zero-rate bias, full-scale input and the nonlinearity (largest and RMS residual of the line, in
// ppm of the full-scale output) over the fitted plateaus, which it returns.
std::vector<Point> line_figures(AxisMetrics& a, const std::vector<Point>& P, const ThresholdFit& f) {
  const double K = f.line[1];
  double zx = 0, zy = 0, max_abs_x = 0, max_res = 0, ss = 0;
  std::size_t nz = 0, n = 0;
  std::vector<Point> fit;
  for (std::size_t k = 0; k < P.size(); ++k) {
    if (!f.in_fit[k]) continue;
    fit.push_back(P[k]);
    if (is_zero(P[k])) zx += P[k].x, zy += P[k].y, ++nz;
    const double r = P[k].y - f.line[0] - K * P[k].x;
    max_res = std::max(max_res, std::abs(r));
    ss += r * r;
    ++n;
    max_abs_x = std::max(max_abs_x, std::abs(P[k].x));
  }
  a.plateaus_fitted = n;
  a.bias_zero_dps = (zy / static_cast<double>(nz) - K * zx / static_cast<double>(nz)) / K;
  a.full_scale_input_dps = max_abs_x;
  const double fso = std::abs(K) * max_abs_x;
  a.residual_max_dps = max_res;
  a.nonlinearity_ppm = max_res / fso * 1e6;
  a.nonlinearity_rms_ppm = std::sqrt(ss / static_cast<double>(n)) / fso * 1e6;
  return fit;
}

// One bias, separate slopes for positive and negative inputs over the fitted plateaus.
void asymmetry(AxisMetrics& a, const std::vector<Point>& fit, Notes& notes) {
  Eigen::MatrixXd A(static_cast<long>(fit.size()), 3);
  Eigen::VectorXd y(static_cast<long>(fit.size()));
  for (std::size_t k = 0; k < fit.size(); ++k) {
    A.row(static_cast<long>(k)) << 1.0, std::max(fit[k].x, 0.0), std::min(fit[k].x, 0.0);
    y[static_cast<long>(k)] = fit[k].y;
  }
  if (const auto c = solve(A, y)) {
    a.scale_factor_pos = (*c)[1];
    a.scale_factor_neg = (*c)[2];
    a.asymmetry_ppm = (a.scale_factor_pos - a.scale_factor_neg) / a.scale_factor * 1e6;
  } else {
    notes.push_back(fmt::format("{} axis: no asymmetry without sensed rates of both signs", axis_letter(a.axis)));
  }
}

// The smallest increment above the base that passes the criterion against the base plateaus
// around it.
void resolution(
    AxisMetrics& a, const std::vector<Point>& P, const ResolutionTest& test, double criterion, Notes& notes) {
  if (!test.base) return;
  const double base = *test.base, K = a.scale_factor;
  a.resolution_base_dps = base;
  std::vector<std::pair<double, bool>> steps;
  for (std::size_t k = 0; k < P.size(); ++k) {
    if (!test.is_step(P[k])) continue;
    const auto ref = reference(P, k, [&](const Point& q) { return test.is_base(q); });
    if (!ref) continue;
    const double expected = K * (P[k].x - ref->first);
    steps.emplace_back(std::round(std::abs(P[k].rate - base) * 1e9) / 1e9,  // the plan's decimal
                       reaches_fraction(P[k].y - ref->second, expected, criterion));
  }
  a.resolution_steps = steps.size();
  const Onset r = onset(steps);
  a.resolution_dps = r.value;
  a.resolution_upper_bound = r.upper_bound;
  if (steps.empty())
    notes.push_back(fmt::format("{} axis: base rate {:g} deg/s but no increments within {:g} deg/s of it",
                                axis_letter(a.axis), base, test.max_step_dps));
  else if (std::isnan(r.value))
    notes.push_back(
        fmt::format("{} axis: the largest increment above {:g} deg/s fails the {:g} % criterion; no resolution",
                    axis_letter(a.axis), base, 100 * criterion));
}

// Every figure of one axis that its own plateaus give; false when they give none.
bool axis_figures(
    AxisMetrics& a, const std::vector<Point>& P, std::vector<bool>& in_fit, const MetricsOptions& o, Notes& notes) {
  const char name = axis_letter(a.axis);
  in_fit.assign(P.size(), false);
  std::size_t zeros = 0, nonzero = 0;
  for (const Point& q : P) (is_zero(q) ? zeros : nonzero)++;
  if (zeros == 0 || nonzero < 2) {
    notes.push_back(fmt::format("{} axis: {} zero-rate and {} rotating plateaus; the figures need one and two or more",
                                name, zeros, nonzero));
    return false;
  }
  const ResolutionTest test = resolution_base(P, o);
  const ThresholdFit f = fit_with_threshold(P, line_candidates(P, test), o.criterion);
  in_fit = f.in_fit;
  if (!std::isfinite(f.line[1])) {
    notes.push_back(fmt::format("{} axis: too few distinct rates for a line fit", name));
    return false;
  }
  threshold_figures(a, f, o.criterion, notes);
  asymmetry(a, line_figures(a, P, f), notes);
  resolution(a, P, test, o.criterion, notes);
  return true;
}

// Cross-axis sensitivity: the output of axis i against the sensed input of each other axis j,
// in % of axis i's scale factor.
void cross_axis(Metrics& out,
                const PlateauTable& means,
                const std::array<std::vector<Point>, 3>& pts,
                const std::array<std::vector<bool>, 3>& used) {
  for (int i = 0; i < 3; ++i) {
    AxisMetrics& a = out.axes[static_cast<std::size_t>(i)];
    if (!std::isfinite(a.scale_factor)) continue;
    for (int j = 0; j < 3; ++j) {
      if (j == i) continue;
      std::vector<Point> cross;
      const std::vector<Point>& P = pts[static_cast<std::size_t>(j)];
      const std::vector<bool>& in_fit = used[static_cast<std::size_t>(j)];
      std::size_t k = 0;
      for (const Plateau& p : means.rows) {
        if (p.axis != j) continue;
        if (in_fit.size() == P.size() && in_fit[k]) cross.push_back({k, p.true_dps[j], p.raw_dps[i], p.rate_dps});
        ++k;
      }
      if (const auto c = line(cross)) a.cross_axis_percent[j] = (*c)[1] / a.scale_factor * 100.0;
    }
  }
}

// Bias stability: 10 s and 100 s averages over the longest zero-rate plateau of the log.
void bias_stability(Metrics& out, const PlateauTable& means, const RateLog* log) {
  if (!log) {
    out.notes.push_back("bias stability: give the log (--log) the means were segmented from");
    return;
  }
  const Plateau* longest = nullptr;
  for (const Plateau& p : means.rows)
    if (p.rate_dps == 0 && std::isfinite(p.t_start_s) && std::isfinite(p.t_end_s) &&
        (!longest || p.t_end_s - p.t_start_s > longest->t_end_s - longest->t_start_s))
      longest = &p;
  if (!longest) {
    out.notes.push_back("bias stability: the means give no zero-rate plateau with t_start_s and t_end_s");
    return;
  }
  for (int i = 0; i < 3; ++i) {
    AxisMetrics& a = out.axes[static_cast<std::size_t>(i)];
    const double K = std::isfinite(a.scale_factor) ? a.scale_factor : 1.0;
    a.bias_stability_10s = stability(*log, i, longest->t_start_s, longest->t_end_s, 10.0, K);
    a.bias_stability_100s = stability(*log, i, longest->t_start_s, longest->t_end_s, 100.0, K);
  }
  const double span = longest->t_end_s - longest->t_start_s;
  if (span < 200)
    out.notes.push_back(fmt::format(
        "bias stability: the longest zero-rate plateau ({:g} to {:g} s) holds {:.0f} s; 100 s averages need "
        "200 s or more (plan --zero-hold-s)",
        longest->t_start_s, longest->t_end_s, span));
}

}  // namespace

Metrics compute_metrics(const PlateauTable& means, const RateLog* log, const MetricsOptions& o) {
  o.validate();
  Metrics out;
  out.source = means.source;
  out.criterion = o.criterion;
  std::array<std::vector<Point>, 3> pts;  // each axis' plateaus, in table order
  for (const Plateau& p : means.rows)
    pts[static_cast<std::size_t>(p.axis)].push_back(
        {pts[static_cast<std::size_t>(p.axis)].size(), p.true_dps[p.axis], p.raw_dps[p.axis], p.rate_dps});
  std::array<std::vector<bool>, 3> used;  // plateaus of each axis in its line fit
  for (int i = 0; i < 3; ++i) {
    AxisMetrics& a = out.axes[static_cast<std::size_t>(i)];
    a.axis = i;
    axis_figures(a, pts[static_cast<std::size_t>(i)], used[static_cast<std::size_t>(i)], o, out.notes);
  }
  cross_axis(out, means, pts, used);
  bias_stability(out, means, log);
  return out;
}

Json metrics_to_json(const Metrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json out = Json::object();
  for (const AxisMetrics& a : m.axes) {
    Json cross = Json::object();
    for (int j = 0; j < 3; ++j)
      if (j != a.axis) cross[axis_name(j)] = num(a.cross_axis_percent[j]);
    auto stab = [&](const StabilityFigure& f) {
      return Json{{"window_s", f.window_s}, {"averages", f.averages}, {"sigma_dph", num(f.sigma_dph)}};
    };
    out[axis_name(a.axis)] = {{"plateaus_fitted", a.plateaus_fitted},
                              {"scale_factor", num(a.scale_factor)},
                              {"scale_factor_pos", num(a.scale_factor_pos)},
                              {"scale_factor_neg", num(a.scale_factor_neg)},
                              {"bias_dps", num(a.bias_fit_dps)},
                              {"bias_zero_rate_dps", num(a.bias_zero_dps)},
                              {"full_scale_input_dps", num(a.full_scale_input_dps)},
                              {"nonlinearity_ppm", num(a.nonlinearity_ppm)},
                              {"nonlinearity_rms_ppm", num(a.nonlinearity_rms_ppm)},
                              {"residual_max_dps", num(a.residual_max_dps)},
                              {"asymmetry_ppm", num(a.asymmetry_ppm)},
                              {"cross_axis_percent", cross},
                              {"threshold_dps", num(a.threshold_dps)},
                              {"threshold_pos_dps", num(a.threshold_pos_dps)},
                              {"threshold_neg_dps", num(a.threshold_neg_dps)},
                              {"threshold_upper_bound", a.threshold_upper_bound},
                              {"not_sensed_dps", a.not_sensed_dps},
                              {"resolution_base_dps", num(a.resolution_base_dps)},
                              {"resolution_dps", num(a.resolution_dps)},
                              {"resolution_upper_bound", a.resolution_upper_bound},
                              {"resolution_steps", a.resolution_steps},
                              {"bias_stability_10s_dph", num(a.bias_stability_10s.sigma_dph)},
                              {"bias_stability_100s_dph", num(a.bias_stability_100s.sigma_dph)},
                              {"bias_stability", {stab(a.bias_stability_10s), stab(a.bias_stability_100s)}}};
  }
  out["notes"] = m.notes;
  return out;
}

std::string metrics_table(const Metrics& m) {
  std::string s = "Figures of merit per axis (IEEE Std 952 / 1431 rate-test data reduction, IEEE Std 528 terms)\n";
  auto row = [&](const std::string& label, auto value) {
    s += fmt::format("  {:<38}", label);
    for (const AxisMetrics& a : m.axes) s += fmt::format(" {:>14}", value(a));
    s += "\n";
  };
  auto f = [](double v, const char* spec) {
    return std::isfinite(v) ? fmt::format(fmt::runtime(spec), v) : std::string("-");
  };
  s += fmt::format("  {:<38} {:>14} {:>14} {:>14}\n", "", "x", "y", "z");
  row("plateaus in the line fit", [](const AxisMetrics& a) { return std::to_string(a.plateaus_fitted); });
  row("scale factor ((deg/s)/(deg/s))", [&](const AxisMetrics& a) { return f(a.scale_factor, "{:.6f}"); });
  row("bias, line fit (deg/s)", [&](const AxisMetrics& a) { return f(a.bias_fit_dps, "{:+.5f}"); });
  row("bias, zero-rate plateaus (deg/s)", [&](const AxisMetrics& a) { return f(a.bias_zero_dps, "{:+.5f}"); });
  row("full-scale input tested (deg/s)", [&](const AxisMetrics& a) { return f(a.full_scale_input_dps, "{:g}"); });
  row("nonlinearity, max (ppm of FS output)", [&](const AxisMetrics& a) { return f(a.nonlinearity_ppm, "{:.0f}"); });
  row("nonlinearity, RMS (ppm of FS output)",
      [&](const AxisMetrics& a) { return f(a.nonlinearity_rms_ppm, "{:.0f}"); });
  row("asymmetry (ppm)", [&](const AxisMetrics& a) { return f(a.asymmetry_ppm, "{:+.0f}"); });
  for (int j = 0; j < 3; ++j)
    row(fmt::format("cross-axis from {} (% of scale factor)", axis_letter(j)),
        [&](const AxisMetrics& a) { return f(a.cross_axis_percent[j], "{:+.3f}"); });
  row("threshold (deg/s)", [&](const AxisMetrics& a) {
    return (a.threshold_upper_bound && std::isfinite(a.threshold_dps) ? "<= " : "") + f(a.threshold_dps, "{:g}");
  });
  row("resolution (deg/s)", [&](const AxisMetrics& a) {
    return (a.resolution_upper_bound && std::isfinite(a.resolution_dps) ? "<= " : "") + f(a.resolution_dps, "{:g}");
  });
  row("bias stability, 10 s (deg/h)",
      [&](const AxisMetrics& a) { return f(a.bias_stability_10s.sigma_dph, "{:.2f}"); });
  row("bias stability, 100 s (deg/h)",
      [&](const AxisMetrics& a) { return f(a.bias_stability_100s.sigma_dph, "{:.2f}"); });
  for (const AxisMetrics& a : m.axes)
    if (!a.not_sensed_dps.empty()) {
      std::string list;
      for (double v : a.not_sensed_dps) list += fmt::format("{}{:+g}", list.empty() ? "" : " ", v);
      s += fmt::format("  {} axis does not sense (below {:g} % of the expected output): {} deg/s\n",
                       axis_letter(a.axis), 100 * m.criterion, list);
    }
  for (const std::string& note : m.notes) s += "  note: " + note + "\n";
  return s;
}

}  // namespace gyrocal
