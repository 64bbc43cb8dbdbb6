// The IEEE Std 952 noise terms read off an Allan deviation curve, and the fitted noise model.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/lsq.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/noise/allan.hpp"

namespace gyrocal {

double NoiseTerms::model_dev(double tau) const {
  const double v = 3 * fit_quantization * fit_quantization / (tau * tau) + fit_white * fit_white / tau +
                   kFlickerFloor * kFlickerFloor * fit_bias_instability * fit_bias_instability +
                   fit_random_walk * fit_random_walk * tau / 3 + fit_ramp * fit_ramp * tau * tau / 2;
  return std::sqrt(v);
}

namespace {

// The stretch of the curve (consecutive segments whose log-log slope is within 1/4 of slope)
// with the most degrees of freedom, and the line of that slope through it, read at tau_ref.
NoiseReading line_reading(const std::vector<AllanPoint>& c,
                          std::size_t lo,
                          std::size_t hi,
                          double slope,
                          double tau_ref,
                          double factor,
                          const std::string& what) {
  NoiseReading r;
  r.tau_s = tau_ref;
  std::size_t best_first = 0, best_last = 0;
  double best_weight = 0;
  for (std::size_t i = lo; i + 1 <= hi && i + 1 < c.size();) {
    auto ok = [&](std::size_t k) {
      const double s = std::log(c[k + 1].dev / c[k].dev) / std::log(c[k + 1].tau_s / c[k].tau_s);
      return std::abs(s - slope) <= 0.25 && std::min(c[k].edf, c[k + 1].edf) >= 3;
    };
    if (!ok(i)) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 <= hi && j + 1 < c.size() && ok(j)) ++j;  // segments i .. j-1, points i .. j
    double w = 0;
    for (std::size_t k = i; k <= j; ++k) w += c[k].edf;
    if (w > best_weight) best_weight = w, best_first = i, best_last = j;
    i = j;
  }
  if (best_weight == 0) {
    r.note = fmt::format("no stretch of the curve has the {} slope {:+g}", what, slope);
    return r;
  }
  // The line through the (up to) three points of the stretch nearest tau_ref, weighted by edf:
  // a reading at tau_ref where the stretch covers it, the stretch's end extended where not.
  std::vector<std::size_t> pts;
  for (std::size_t k = best_first; k <= best_last; ++k) pts.push_back(k);
  std::sort(pts.begin(), pts.end(), [&](std::size_t a, std::size_t b) {
    return std::abs(std::log(c[a].tau_s / tau_ref)) < std::abs(std::log(c[b].tau_s / tau_ref));
  });
  pts.resize(std::min<std::size_t>(pts.size(), 3));
  double sw = 0, s = 0;
  for (std::size_t k : pts) {
    s += c[k].edf * (std::log(c[k].dev) - slope * std::log(c[k].tau_s));
    sw += c[k].edf;
  }
  r.points = pts.size();
  r.from_tau_s = c[best_first].tau_s;
  r.to_tau_s = c[best_last].tau_s;
  r.value = std::exp(s / sw) * std::pow(tau_ref, slope) * factor;
  return r;
}

// The weighted non-negative least-squares fit of the five terms to the points lo..hi.
void fit_model(const std::vector<AllanPoint>& c, std::size_t lo, std::size_t hi, NoiseTerms& t) {
  const long P = static_cast<long>(hi + 1 - lo);
  Eigen::MatrixXd A(P, 5);
  Eigen::VectorXd y(P);
  for (long i = 0; i < P; ++i) {
    const AllanPoint& q = c[lo + static_cast<std::size_t>(i)];
    const double tau = q.tau_s, v = q.dev;
    // Relative sd of the AVAR estimate, sqrt(2 / edf), and 10 % for what the model leaves out.
    const double w = 1.0 / (v * v * std::sqrt(2.0 / q.edf + 0.01));
    A.row(i) << 3 / (tau * tau), 1 / tau, kFlickerFloor * kFlickerFloor, tau / 3, tau * tau / 2;
    A.row(i) *= w;
    y[i] = v * v * w;
  }
  double best = INFINITY;
  Eigen::VectorXd coef = Eigen::VectorXd::Zero(5);
  for (unsigned mask = 1; mask < 32; ++mask) {
    std::vector<long> cols;
    for (long j = 0; j < 5; ++j)
      if (mask & (1u << j)) cols.push_back(j);
    if (static_cast<long>(cols.size()) > P) continue;
    Eigen::MatrixXd As(P, static_cast<long>(cols.size()));
    Eigen::VectorXd scale(static_cast<long>(cols.size()));
    for (std::size_t j = 0; j < cols.size(); ++j) {
      scale[static_cast<long>(j)] = A.col(cols[j]).norm();
      As.col(static_cast<long>(j)) = A.col(cols[j]) / scale[static_cast<long>(j)];
    }
    const LsqSolution lsq = least_squares(As, y, LsqMethod::qr, -1);
    if (!lsq.full_rank()) continue;
    const Eigen::VectorXd s = lsq.x.col(0);
    if ((s.array() < 0).any()) continue;
    const double res = (As * s - y).squaredNorm();
    if (res < best) {
      best = res;
      coef.setZero();
      for (std::size_t j = 0; j < cols.size(); ++j)
        coef[cols[j]] = s[static_cast<long>(j)] / scale[static_cast<long>(j)];
    }
  }
  t.fit_quantization = std::sqrt(coef[0]);
  t.fit_white = std::sqrt(coef[1]);
  t.fit_bias_instability = std::sqrt(coef[2]);
  t.fit_random_walk = std::sqrt(coef[3]);
  t.fit_ramp = std::sqrt(coef[4]);
}

}  // namespace

NoiseTerms noise_terms(const std::vector<AllanPoint>& c) {
  NoiseTerms t;
  if (c.size() < 2) {
    const std::string note = "the log is too short: fewer than two taus";
    for (NoiseReading* r : {&t.quantization, &t.white, &t.bias_instability, &t.random_walk, &t.ramp}) r->note = note;
    return t;
  }
  // A sensor's low-pass filter makes the curve rise over the shortest taus before the white noise
  // takes over: points before a first peak at tau <= 1 s are left out of readings and fit.
  std::size_t s0 = 0;
  if (c.size() > 2 && c[1].dev > c[0].dev) {
    std::size_t p = 1;
    while (p + 1 < c.size() && c[p + 1].dev > c[p].dev) ++p;
    if (p + 1 < c.size() && c[p].tau_s <= 1.0) s0 = p;
  }
  // Bias instability: the minimum, among the points with 3 or more degrees of freedom (the last
  // one or two taus of a log rest on a handful of clusters).
  std::size_t eligible = c.size();
  while (eligible > s0 + 1 && c[eligible - 1].edf < 3) --eligible;
  std::size_t k = s0;
  for (std::size_t i = s0 + 1; i < eligible; ++i)
    if (c[i].dev < c[k].dev) k = i;
  NoiseReading& b = t.bias_instability;
  b.value = c[k].dev / kFlickerFloor;
  b.tau_s = c[k].tau_s;
  b.points = 1;
  if (k + 1 == eligible) {
    b.upper_bound = true;
    const std::size_t few = c.size() - eligible;
    b.note = fmt::format(
        "the curve is lowest at tau {:g} s, the longest tau with 3 or more degrees of freedom{}: the minimum may lie "
        "beyond, and the bias instability below this value; a longer log shows it",
        c[k].tau_s,
        few == 0 ? std::string()
                 : fmt::format(" (the {} longer tau{} up to {:g} s rest on too few clusters to tell)", few,
                               few == 1 ? "" : "s", c.back().tau_s));
  } else if (k == s0) {
    b.note = "the curve is lowest at the shortest tau: it rises from there, so the flicker floor is not resolved";
  }
  // The terms in the order IEEE Std 952 draws them: quantisation and white noise before the
  // minimum, random walk and ramp after it.
  t.quantization = line_reading(c, s0, k, -1.0, std::sqrt(3.0), 1.0, "quantisation");
  t.white = line_reading(c, s0, k, -0.5, 1.0, 1.0, "white-noise (random walk of the integral)");
  t.random_walk = line_reading(c, k, c.size() - 1, 0.5, 3.0, 1.0, "random-walk");
  t.ramp = line_reading(c, k, c.size() - 1, 1.0, std::sqrt(2.0), 1.0, "ramp");
  // The weighted non-negative fit of the whole model (from f0 on): every subset of the five
  // terms, the feasible one with the least weighted residual. The fit must explain every point it
  // is fitted to: its deviation within the point's interval widened by the 10 % the weights allow
  // for what the model leaves out (kFitAllowance). Where it does not, the end of the stretch on
  // the side of the worst point is dropped and the fit repeated; the stretch kept is reported.
  std::size_t f0 = s0;
  if (const NoiseReading* first = t.quantization.value ? &t.quantization : t.white.value ? &t.white : nullptr)
    while (f0 < c.size() && c[f0].tau_s < first->from_tau_s) ++f0;
  std::size_t lo = f0, hi = c.size() - 1;
  while (true) {
    fit_model(c, lo, hi, t);
    std::size_t worst = lo;
    double worst_excess = 0;
    for (std::size_t i = lo; i <= hi; ++i) {
      const double m = t.model_dev(c[i].tau_s);
      const double excess =
          std::max({std::log(m / (c[i].dev_high * kFitAllowance)), std::log(c[i].dev_low / kFitAllowance / m), 0.0});
      if (!(excess <= worst_excess)) worst_excess = excess, worst = i;
    }
    if (worst_excess == 0 || hi - lo + 1 <= 3) break;
    if (worst - lo <= hi - worst)
      ++lo;
    else
      --hi;
  }
  t.fit_from_tau_s = c[lo].tau_s;
  t.fit_to_tau_s = c[hi].tau_s;
  if (lo > f0 || hi + 1 < c.size())
    t.fit_note = fmt::format(
        "the fitted model follows the curve from tau {:g} s to {:g} s{}{}: outside that stretch the five terms cannot "
        "explain it within its intervals",
        c[lo].tau_s, c[hi].tau_s, lo > f0 ? fmt::format("; it leaves out {} shorter tau(s)", lo - f0) : "",
        hi + 1 < c.size() ? fmt::format("; it leaves out {} longer tau(s)", c.size() - 1 - hi) : "");
  return t;
}

}  // namespace gyrocal
