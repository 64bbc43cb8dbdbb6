#include "gyrocal/models/thermal_fit.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <map>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/plan/plan.hpp"

namespace gyrocal {

namespace {

constexpr EnumTable<Hysteresis, 3> kHysteresis{
    "hysteresis", {{{Hysteresis::off, "off"}, {Hysteresis::lag, "lag"}, {Hysteresis::automatic, "auto"}}}};

// Means over fixed intervals of log time, built block by block.
class SeriesBuilder {
 public:
  SeriesBuilder(std::string source, double interval_s) : interval_s_(interval_s) { out_.source = std::move(source); }
  void add(const RateLog& block) {
    const std::vector<double>& t = block.t_s();
    const std::vector<double>& temp = block.column("temp");
    const std::vector<double>* g[3] = {&block.raw_dps(0), &block.raw_dps(1), &block.raw_dps(2)};
    for (std::size_t r = 0; r < block.rows(); ++r) {
      if (!(temp[r] >= kMinAmbientC && temp[r] <= kMaxAmbientC))
        throw_at(block.source, block.line_of(r),
                 fmt::format("temp is {} deg C, outside {:g} to {:g}: not a gyro's temperature in deg C (raw counts "
                             "need converting first)",
                             temp[r], kMinAmbientC, kMaxAmbientC));
      if (std::isnan(t0_)) t0_ = t[r];
      const auto k = static_cast<long long>(std::floor((t[r] - t0_) / interval_s_));
      if (k != index_) flush(), index_ = k;
      ++n_;
      sum_t_ += t[r] - t0_;
      sum_temp_ += temp[r];
      out_.min_temp_c = std::min(out_.min_temp_c, temp[r]);
      out_.max_temp_c = std::max(out_.max_temp_c, temp[r]);
      for (int i = 0; i < 3; ++i) sum_g_[i] += (*g[i])[r];
    }
    out_.total_samples += block.rows();
  }
  ThermalSeries finish() {
    flush();
    return std::move(out_);
  }

 private:
  void flush() {
    if (n_ == 0) return;
    const double n = static_cast<double>(n_);
    out_.t_s.push_back(t0_ + sum_t_ / n);
    out_.temp_c.push_back(sum_temp_ / n);
    for (int i = 0; i < 3; ++i) out_.raw_dps[static_cast<std::size_t>(i)].push_back(sum_g_[i] / n);
    out_.samples.push_back(n);
    n_ = 0;
    sum_t_ = sum_temp_ = 0;
    sum_g_[0] = sum_g_[1] = sum_g_[2] = 0;
  }
  double interval_s_;
  ThermalSeries out_;
  double t0_ = NAN;
  long long index_ = -1;
  std::size_t n_ = 0;
  double sum_t_ = 0, sum_temp_ = 0, sum_g_[3] = {0, 0, 0};
};

void check_thermal_columns(const std::vector<std::string>& names, const std::string& source) {
  const auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  if (!has("temp"))
    throw_at(source, 0,
             "the log has no temp column: a thermal fit needs the gyro's own temperature (deg C) on every row (a "
             "serial capture names its columns with --columns)");
}

void check_static(const RateLog& block, const std::string& source) {
  if (!block.has_true_rate()) return;
  for (int i = 0; i < 3; ++i)
    for (std::size_t r = 0; r < block.rows(); ++r)
      if (block.true_dps(i)[r] != 0.0)
        throw_at(source, block.line_of(r),
                 fmt::format("the table turns here (w{} = {:g} deg/s): a thermal fit takes a static session, the "
                             "board at rest while the temperature moves (rate-table runs at several soaks: --soaks)",
                             "xyz"[i], block.true_dps(i)[r]));
}

void check_interval(double interval_s) {
  if (!(interval_s > 0 && interval_s <= 3600)) throw_usage("the thermal series' interval must be from 0 to 3600 s");
}

// A bin's means: of the temperature, of the raw output, and of the powers of the scaled
// temperature x = (T - tref) / half, which make a polynomial's fit to bin means exact (the mean of
// a curve over a bin is not its value at the bin's mean temperature).
constexpr int kMaxPower = 6;
struct Bin {
  double weight = 0, temp_c = 0;  // weight: samples
  std::array<double, 3> raw_dps{};
  std::array<double, kMaxPower + 1> x_power{};
  std::size_t points = 0;
};

struct Binned {
  std::vector<Bin> bins;        // occupied only, by temperature
  std::vector<std::size_t> of;  // bin of each mean
};

Binned make_bins(const ThermalSeries& s, const std::vector<double>& temps, double bin_c, double tref, double half) {
  const double lo = *std::min_element(temps.begin(), temps.end());
  std::map<long long, std::size_t> slot;
  std::vector<long long> key(temps.size());
  for (std::size_t k = 0; k < temps.size(); ++k) {
    key[k] = static_cast<long long>(std::floor((temps[k] - lo) / bin_c));
    slot.emplace(key[k], 0);
  }
  Binned b;
  for (auto& [k, index] : slot) index = b.bins.size(), b.bins.emplace_back();
  b.of.resize(temps.size());
  for (std::size_t k = 0; k < temps.size(); ++k) {
    const std::size_t j = slot[key[k]];
    b.of[k] = j;
    Bin& bin = b.bins[j];
    const double w = s.samples[k];
    bin.weight += w;
    bin.temp_c += w * temps[k];
    for (std::size_t i = 0; i < 3; ++i) bin.raw_dps[i] += w * s.raw_dps[i][k];
    const double x = (temps[k] - tref) / half;
    double xk = 1;
    for (double& m : bin.x_power) m += w * xk, xk *= x;
    ++bin.points;
  }
  for (Bin& bin : b.bins) {
    bin.temp_c /= bin.weight;
    for (double& g : bin.raw_dps) g /= bin.weight;
    for (double& m : bin.x_power) m /= bin.weight;
  }
  return b;
}

// The temperatures a log covers that a polynomial can tell apart: runs of adjacent bins are
// clusters, and a cluster counts once per 2 deg C it spans (an isothermal soak, spread over a bin
// or two by noise and steps, counts once).
std::size_t distinct_temperatures(const std::vector<Bin>& bins, double bin_c) {
  std::size_t count = 0;
  std::size_t first = 0;
  for (std::size_t j = 1; j <= bins.size(); ++j)
    if (j == bins.size() || bins[j].temp_c - bins[j - 1].temp_c > 1.5 * bin_c) {
      const double span = bins[j - 1].temp_c - bins[first].temp_c;
      count += 1 + static_cast<std::size_t>(std::floor(span / 2.0));
      first = j;
    }
  return count;
}

struct PolyFit {
  Eigen::MatrixXd coefficients, standard_errors;  // 3 x (degree + 1), in (T - tref)^k
  bool ok = false;
};

// Least squares of the bins' means (those with use[j]) on powers of (T - tref) / half, half the
// range, for conditioning; coefficients scaled back to deg C.
PolyFit fit_poly(
    const std::vector<Bin>& bins, const std::vector<bool>& use, int degree, double half, bool equal_weights) {
  std::vector<std::size_t> rows;
  for (std::size_t j = 0; j < bins.size(); ++j)
    if (use[j]) rows.push_back(j);
  PolyFit out;
  const auto p = static_cast<Eigen::Index>(degree + 1);
  if (static_cast<Eigen::Index>(rows.size()) < p) return out;
  Eigen::MatrixXd A(static_cast<Eigen::Index>(rows.size()), p), Y(A.rows(), 3);
  for (Eigen::Index r = 0; r < A.rows(); ++r) {
    const Bin& b = bins[rows[static_cast<std::size_t>(r)]];
    const double w = equal_weights ? 1.0 : std::sqrt(b.weight);
    for (Eigen::Index k = 0; k < p; ++k) A(r, k) = w * b.x_power[static_cast<std::size_t>(k)];
    for (Eigen::Index i = 0; i < 3; ++i) Y(r, i) = w * b.raw_dps[static_cast<std::size_t>(i)];
  }
  const LsqSolution sol = least_squares(A, Y, LsqMethod::svd, 1e-12);
  if (!sol.full_rank()) return out;
  const Eigen::MatrixXd residual = A * sol.x - Y;
  const double dof = static_cast<double>(A.rows() - p);
  out.coefficients.resize(3, p);
  out.standard_errors.resize(3, p);
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double s2 = dof > 0 ? residual.col(i).squaredNorm() / dof : 0.0;
    for (Eigen::Index k = 0; k < p; ++k) {
      const double scale = std::pow(half, -static_cast<double>(k));
      out.coefficients(i, k) = sol.x(k, i) * scale;
      out.standard_errors(i, k) = std::sqrt(s2 * sol.unscaled_covariance(k, k)) * scale;
    }
  }
  out.ok = true;
  return out;
}

double eval_axis(const Eigen::MatrixXd& c, int axis, double x) {
  double p = c(axis, c.cols() - 1);
  for (Eigen::Index k = c.cols() - 2; k >= 0; --k) p = p * x + c(axis, k);
  return p;
}

// Held-out RMS error (deg/s, all axes) over the means: the bins fall in 4 x folds bands of equal
// temperature width, band j left out with fold j mod folds; each bin counts alike.
double heldout_rms(const ThermalSeries& s,
                   const std::vector<double>& temps,
                   const Binned& b,
                   int degree,
                   const ThermalFitOptions& o,
                   double tref,
                   double half) {
  const double lo = b.bins.front().temp_c, hi = b.bins.back().temp_c;
  const int bands = 4 * o.folds;
  std::vector<int> fold(b.bins.size());
  for (std::size_t j = 0; j < b.bins.size(); ++j) {
    const int band = std::min(bands - 1, static_cast<int>((b.bins[j].temp_c - lo) / (hi - lo) * bands));
    fold[j] = band % o.folds;
  }
  double sum = 0;
  std::size_t bins_counted = 0;
  for (int f = 0; f < o.folds; ++f) {
    std::vector<bool> use(b.bins.size());
    for (std::size_t j = 0; j < b.bins.size(); ++j) use[j] = fold[j] != f;
    const PolyFit fit = fit_poly(b.bins, use, degree, half, o.equal_temperature_weights);
    if (!fit.ok) return INFINITY;
    for (std::size_t k = 0; k < temps.size(); ++k) {
      const std::size_t j = b.of[k];
      if (use[j]) continue;
      const double x = std::clamp(temps[k], lo, hi) - tref;
      double e2 = 0;
      for (int i = 0; i < 3; ++i) {
        const double e = s.raw_dps[static_cast<std::size_t>(i)][k] - eval_axis(fit.coefficients, i, x);
        e2 += e * e;
      }
      sum += e2 / 3.0 / static_cast<double>(b.bins[j].points);
    }
    for (std::size_t j = 0; j < b.bins.size(); ++j) bins_counted += use[j] ? 0 : 1;
  }
  return bins_counted > 0 ? std::sqrt(sum / static_cast<double>(bins_counted)) : INFINITY;
}

struct Candidate {
  double lag_s = 0;
  std::vector<double> temps;
  Binned binned;
  double tref = 0, half = 1;
};

Candidate candidate(const ThermalSeries& s, double lag_s, double bin_c) {
  Candidate c;
  c.lag_s = lag_s;
  c.temps = lagged_temperatures(s, lag_s);
  const double lo = *std::min_element(c.temps.begin(), c.temps.end());
  const double hi = *std::max_element(c.temps.begin(), c.temps.end());
  c.tref = 0.5 * (lo + hi);
  c.half = std::max(0.5 * (hi - lo), 1e-6);
  c.binned = make_bins(s, c.temps, bin_c, c.tref, c.half);
  return c;
}

// The lag with the least held-out error, from 10 s to 3 h in steps of 20 %.
std::pair<double, double> best_lag(const ThermalSeries& s, int degree, const ThermalFitOptions& o) {
  double best = INFINITY, best_lag = 0;
  for (double lag = 10; lag <= 10800; lag *= 1.2) {
    const Candidate c = candidate(s, lag, o.bin_c);
    if (c.binned.bins.size() < static_cast<std::size_t>(degree + 2)) continue;
    const double e = heldout_rms(s, c.temps, c.binned, degree, o, c.tref, c.half);
    if (e < best) best = e, best_lag = lag;
  }
  return {best_lag, best};
}

std::string axis_list(const Eigen::Vector3d& v, const char* fmt_one) {
  return fmt::format("{}, {}, {}", fmt::format(fmt::runtime(fmt_one), v[0]), fmt::format(fmt::runtime(fmt_one), v[1]),
                     fmt::format(fmt::runtime(fmt_one), v[2]));
}

}  // namespace

Hysteresis parse_hysteresis(const std::string& name) { return kHysteresis.parse(name); }

void ThermalFitOptions::validate() const {
  if (!(degree >= -1 && degree <= 6)) throw_usage("fit --thermal: --degree must be 0 to 6, or auto");
  if (!(max_degree >= 0 && max_degree <= 6)) throw_usage("fit --thermal: the largest degree tried must be 0 to 6");
  if (!(bin_c >= 0.01 && bin_c <= 10)) throw_usage("fit --thermal: --bin-c must be from 0.01 to 10 deg C");
  if (!(min_span_c >= 0 && min_span_c <= 300)) throw_usage("fit --thermal: --min-span-c must be from 0 to 300 deg C");
  if (!(folds >= 2 && folds <= 20)) throw_usage("fit --thermal: the folds must be 2 to 20");
}

ThermalSeries thermal_series(const RateLog& log, double interval_s) {
  check_interval(interval_s);
  check_thermal_columns(log.names, log.source);
  check_static(log, log.source);
  SeriesBuilder b(log.source, interval_s);
  b.add(log);
  return b.finish();
}

ThermalSeries read_thermal_series(const std::string& path, const LogReadOptions& options, double interval_s) {
  check_interval(interval_s);
  LogReader reader(path, options);
  check_thermal_columns(reader.names(), path);
  SeriesBuilder b(path, interval_s);
  RateLog block;
  while (reader.next(block)) {
    check_static(block, path);
    b.add(block);
  }
  ThermalSeries s = b.finish();
  if (s.size() == 0) throw_at(path, 0, "no data rows after the header");
  return s;
}

std::vector<double> lagged_temperatures(const ThermalSeries& s, double lag_s) {
  std::vector<double> out(s.temp_c);
  if (!(lag_s > 0) || out.empty()) return out;
  double x = s.temp_c[0];
  for (std::size_t k = 1; k < out.size(); ++k) {
    x += lag_step(s.t_s[k] - s.t_s[k - 1], lag_s) * (s.temp_c[k] - x);
    out[k] = x;
  }
  return out;
}

DriftStats thermal_drift(const ThermalSeries& s, const ThermalCorrection* c, const Model* base) {
  const std::vector<double> temps = lagged_temperatures(s, c != nullptr ? c->lag_s : 0.0);
  // 10 s means of the (compensated) output, by log time.
  std::vector<Eigen::Vector3d> means;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double weight = 0;
  long long index = -1;
  const double t0 = s.size() > 0 ? s.t_s.front() : 0.0;
  auto flush = [&] {
    if (weight > 0) means.push_back(sum / weight);
    sum.setZero();
    weight = 0;
  };
  for (std::size_t k = 0; k < s.size(); ++k) {
    const auto j = static_cast<long long>(std::floor((s.t_s[k] - t0) / 10.0));
    if (j != index) flush(), index = j;
    Eigen::Vector3d g(s.raw_dps[0][k], s.raw_dps[1][k], s.raw_dps[2][k]);
    if (c != nullptr) {
      g -= c->offset_dps(temps[k]);
      if (base != nullptr) g = base->rate_dps(g);
    }
    sum += s.samples[k] * g;
    weight += s.samples[k];
  }
  flush();
  DriftStats d;
  if (means.empty()) return d;
  Eigen::Vector3d lo = means.front(), hi = means.front(), mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& m : means) lo = lo.cwiseMin(m), hi = hi.cwiseMax(m), mean += m;
  mean /= static_cast<double>(means.size());
  Eigen::Vector3d ss = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& m : means) ss += (m - mean).cwiseAbs2();
  d.peak_to_peak_dps = hi - lo;
  d.rms_dps = (ss / static_cast<double>(means.size())).cwiseSqrt();
  return d;
}

ThermalFit fit_thermal(const ThermalSeries& s, const ThermalFitOptions& o, std::unique_ptr<Model> base) {
  o.validate();
  ThermalFitReport rep;
  rep.samples = s.total_samples;
  rep.means = s.size();
  if (s.size() < 2) throw_at(s.source, 0, "the log is too short for a thermal fit: it needs minutes of samples");
  Candidate c = candidate(s, 0.0, o.bin_c);
  rep.span_c = s.max_temp_c - s.min_temp_c;
  if (rep.span_c < o.min_span_c)
    throw_at(s.source, 0,
             fmt::format("the log's temperatures span {:.2f} deg C (from {:.2f} to {:.2f}); a thermal fit needs at "
                         "least {:g} deg C, or the model would extrapolate its bias (--min-span-c sets the least span)",
                         rep.span_c, s.min_temp_c, s.max_temp_c, o.min_span_c));
  if (!(rep.span_c > 0)) throw_at(s.source, 0, "every sample of the log has the same temperature: no thermal fit");
  rep.distinct_temperatures = distinct_temperatures(c.binned.bins, o.bin_c);
  // The degree the data allow: one less than the distinct temperatures.
  const int allowed = static_cast<int>(std::min<std::size_t>(6, rep.distinct_temperatures - 1));
  auto warn = [&](std::string w) { rep.warnings.push_back(std::move(w)); };
  int degree = o.degree < 0 ? std::min(3, allowed) : o.degree;
  if (o.degree > allowed) {
    warn(
        fmt::format("the log covers {} distinct temperatures (by 2 deg C), which determine a polynomial of degree "
                    "{} at most: fitted at degree {} instead of {}",
                    rep.distinct_temperatures, allowed, allowed, o.degree));
    degree = allowed;
  }
  if (o.hysteresis != Hysteresis::off && allowed >= 1) {
    rep.hysteresis_tried = true;
    rep.heldout_no_lag_dps = heldout_rms(s, c.temps, c.binned, degree, o, c.tref, c.half);
    const auto [lag, err] = best_lag(s, degree, o);
    rep.best_lag_s = lag;
    rep.heldout_lag_dps = err;
    rep.lag_kept = o.hysteresis == Hysteresis::lag || err <= 0.9 * rep.heldout_no_lag_dps;
    if (rep.lag_kept) c = candidate(s, lag, o.bin_c);
  }
  if (o.degree < 0) {
    const int top = std::min(o.max_degree, allowed);
    double best = INFINITY;
    for (int d = 0; d <= top; ++d) {
      const double e = heldout_rms(s, c.temps, c.binned, d, o, c.tref, c.half);
      rep.degree_heldout_dps.push_back({d, e});
      best = std::min(best, e);
    }
    // The lowest degree within 5 % of the least error: a higher one must earn its terms.
    for (const auto& [d, e] : rep.degree_heldout_dps)
      if (e <= 1.05 * best) {
        degree = d;
        break;
      }
  }
  rep.degree = degree;
  rep.bins = c.binned.bins.size();
  const PolyFit fit = fit_poly(c.binned.bins, std::vector<bool>(c.binned.bins.size(), true), degree, c.half,
                               o.equal_temperature_weights);
  if (!fit.ok)
    throw_at(s.source, 0,
             fmt::format("the thermal fit of degree {} is not determined by the log's {} temperature bins", degree,
                         c.binned.bins.size()));
  ThermalCorrection corr;
  corr.tref_c = c.tref;
  // The range is the temperatures the samples saw (a lag keeps within them).
  corr.tmin_c = std::min(s.min_temp_c, *std::min_element(c.temps.begin(), c.temps.end()));
  corr.tmax_c = std::max(s.max_temp_c, *std::max_element(c.temps.begin(), c.temps.end()));
  corr.lag_s = rep.lag_kept ? c.lag_s : 0.0;
  corr.coefficients_dps = fit.coefficients;
  corr.standard_errors_dps = fit.standard_errors;
  if (base) corr.zero_dps = zero_rate_raw_dps(*base);
  rep.raw = thermal_drift(s, nullptr, nullptr);
  rep.compensated = thermal_drift(s, &corr, base.get());
  auto model = std::make_unique<ThermalModel>(std::move(corr), std::move(base));
  model->fit_record = rep.to_json();
  return {std::move(model), std::move(rep)};
}

Json ThermalFitReport::to_json() const {
  Json doc = {{"samples", samples},
              {"one_second_means", means},
              {"temperature_bins", bins},
              {"distinct_temperatures", distinct_temperatures},
              {"span_c", span_c},
              {"degree", degree},
              {"raw_drift_peak_to_peak_dps", gyrocal::to_json(raw.peak_to_peak_dps)},
              {"raw_drift_rms_dps", gyrocal::to_json(raw.rms_dps)},
              {"residual_drift_peak_to_peak_dps", gyrocal::to_json(compensated.peak_to_peak_dps)},
              {"residual_drift_rms_dps", gyrocal::to_json(compensated.rms_dps)}};
  if (!degree_heldout_dps.empty()) {
    Json d = Json::array();
    for (const auto& [k, e] : degree_heldout_dps) d.push_back({{"degree", k}, {"heldout_rms_dps", e}});
    doc["degree_heldout"] = d;
  }
  if (hysteresis_tried)
    doc["hysteresis"] = {{"heldout_rms_without_lag_dps", heldout_no_lag_dps},
                         {"best_lag_s", best_lag_s},
                         {"heldout_rms_with_lag_dps", heldout_lag_dps},
                         {"kept", lag_kept}};
  if (!warnings.empty()) doc["warnings"] = warnings;
  return doc;
}

std::string ThermalFitReport::text() const {
  if (!soaks.empty()) {
    std::string out = fmt::format("thermal fit of {} rate-table soaks, {} plateaus over {:.2f} deg C; degree {}\n",
                                  soaks.size(), means, span_c, degree);
    out += "  soak deg C  plateaus  bias x, y, z (deg/s)            K diagonal x, y, z\n";
    for (const Soak& s : soaks)
      out += fmt::format("  {:10.2f}  {:8}  {:+9.5f} {:+9.5f} {:+9.5f}  {:.6f} {:.6f} {:.6f}\n", s.temp_c, s.plateaus,
                         s.bias_dps[0], s.bias_dps[1], s.bias_dps[2], s.K(0, 0), s.K(1, 1), s.K(2, 2));
    for (const auto& [d, e] : degree_heldout_dps)
      out += fmt::format("  degree {}: each soak's plateaus predicted from the others, RMS {:.5f} deg/s\n", d, e);
    return out;
  }
  std::string out = fmt::format(
      "thermal fit: {} samples, {} one-second means in {} bins of temperature over {:.2f} deg C ({} distinct); "
      "degree {}\n",
      samples, means, bins, span_c, distinct_temperatures, degree);
  for (const auto& [d, e] : degree_heldout_dps) out += fmt::format("  degree {}: held-out RMS {:.5f} deg/s\n", d, e);
  if (hysteresis_tried)
    out += fmt::format(
        "hysteresis: held-out RMS {:.5f} deg/s without a lag, {:.5f} deg/s with the best lag ({:.4g} s): {}\n",
        heldout_no_lag_dps, heldout_lag_dps, best_lag_s,
        lag_kept ? "the lag is kept" : "not kept (it must lower the error by 10 %)");
  out += "bias drift over the session, 10 s means, x, y, z (deg/s):\n";
  out += "  raw:         max - min " + axis_list(raw.peak_to_peak_dps, "{:.5f}") + "; RMS " +
         axis_list(raw.rms_dps, "{:.5f}") + "\n";
  out += "  compensated: max - min " + axis_list(compensated.peak_to_peak_dps, "{:.5f}") + "; RMS " +
         axis_list(compensated.rms_dps, "{:.5f}") + "\n";
  return out;
}

}  // namespace gyrocal

// ---------------------------------------------------------------- soaks

namespace gyrocal {

namespace {

// The 12 parameters of a soak's linear model: b, then K by rows.
Eigen::Matrix<double, 12, 1> parameters_of(const Soak& s) {
  Eigen::Matrix<double, 12, 1> p;
  p.head<3>() = s.bias_dps;
  for (int e = 0; e < 9; ++e) p[3 + e] = s.K(e / 3, e % 3);
  return p;
}

// Each parameter as a polynomial of degree d in (T - tref) over the soaks used: 12 x (d + 1).
Eigen::MatrixXd soak_polynomials(const std::vector<Soak>& soaks, const std::vector<bool>& use, int d, double tref) {
  std::vector<std::size_t> rows;
  for (std::size_t k = 0; k < soaks.size(); ++k)
    if (use[k]) rows.push_back(k);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(rows.size()), d + 1), Y(A.rows(), 12);
  for (Eigen::Index r = 0; r < A.rows(); ++r) {
    const Soak& s = soaks[rows[static_cast<std::size_t>(r)]];
    for (int k = 0; k <= d; ++k) A(r, k) = std::pow(s.temp_c - tref, k);
    Y.row(r) = parameters_of(s).transpose();
  }
  return least_squares(A, Y, LsqMethod::svd, 1e-12).x.transpose();
}

double eval_row(const Eigen::MatrixXd& c, Eigen::Index row, double x) {
  double p = c(row, c.cols() - 1);
  for (Eigen::Index k = c.cols() - 2; k >= 0; --k) p = p * x + c(row, k);
  return p;
}

// The RMS rate error (deg/s, all axes) of each soak's plateaus compensated by the polynomials of
// degree d fitted to the other soaks.
double soak_heldout(const PlateauTable& means,
                    const std::vector<double>& temps,
                    const std::vector<int>& soak_of,
                    const std::vector<Soak>& soaks,
                    int d,
                    double tref) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t s = 0; s < soaks.size(); ++s) {
    std::vector<bool> use(soaks.size(), true);
    use[s] = false;
    const Eigen::MatrixXd c = soak_polynomials(soaks, use, d, tref);
    for (std::size_t k = 0; k < means.rows.size(); ++k) {
      if (soak_of[k] != static_cast<int>(s)) continue;
      const double x = temps[k] - tref;
      Eigen::Vector3d b;
      Eigen::Matrix3d K;
      for (int i = 0; i < 3; ++i) b[i] = eval_row(c, i, x);
      for (int e = 0; e < 9; ++e) K(e / 3, e % 3) = eval_row(c, 3 + e, x);
      const Eigen::Vector3d e = K.partialPivLu().solve(means.rows[k].raw_dps - b) - means.rows[k].true_dps;
      sum += e.squaredNorm() / 3;
      ++n;
    }
  }
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : INFINITY;
}

}  // namespace

std::vector<PlateauTemperature> plateau_temperatures(const std::string& path,
                                                     const LogReadOptions& options,
                                                     const PlateauTable& means) {
  std::vector<double> sum(means.rows.size(), 0), count(means.rows.size(), 0);
  std::vector<PlateauTemperature> out(means.rows.size(), {0, INFINITY, -INFINITY});
  for (const Plateau& p : means.rows)
    if (std::isnan(p.t_start_s)) throw_at(path, 0, "a plateau without its time span: its temperature is unknown");
  LogReader reader(path, options);
  check_thermal_columns(reader.names(), path);
  RateLog block;
  while (reader.next(block)) {
    const std::vector<double>& t = block.t_s();
    const std::vector<double>& temp = block.column("temp");
    for (std::size_t k = 0; k < means.rows.size(); ++k) {
      const Plateau& p = means.rows[k];
      if (t.empty() || t.back() < p.t_start_s || t.front() > p.t_end_s) continue;
      for (std::size_t r = 0; r < t.size(); ++r)
        if (t[r] >= p.t_start_s && t[r] <= p.t_end_s) {
          sum[k] += temp[r], ++count[k];
          out[k].min_c = std::min(out[k].min_c, temp[r]);
          out[k].max_c = std::max(out[k].max_c, temp[r]);
        }
    }
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (count[k] == 0) throw_at(path, 0, fmt::format("plateau {} has no samples with a temperature", k + 1));
    out[k].mean_c = sum[k] / count[k];
  }
  return out;
}

ThermalFit fit_thermal_soaks(const PlateauTable& all,
                             const std::vector<PlateauTemperature>& spans,
                             const ThermalFitOptions& o) {
  o.validate();
  if (spans.size() != all.rows.size()) throw Error("internal: a temperature for every plateau is needed");
  ThermalFitReport rep;
  // The isothermal plateaus: a plateau whose temperature moved more than 2 deg C is left out.
  PlateauTable means;
  means.source = all.source;
  std::vector<double> temps;
  for (std::size_t k = 0; k < all.rows.size(); ++k)
    if (spans[k].max_c - spans[k].min_c <= 2.0) means.rows.push_back(all.rows[k]), temps.push_back(spans[k].mean_c);
  if (means.rows.size() < all.rows.size())
    rep.warnings.push_back(
        fmt::format("{} of {} plateaus left out: their temperature moved more than 2 deg C (the "
                    "rests while the chamber ramps)",
                    all.rows.size() - means.rows.size(), all.rows.size()));
  if (means.rows.empty()) throw_at(all.label(), 0, "no plateau held one temperature: no soak to fit");
  // The soaks: plateaus sorted by temperature, a new soak at a gap of 3 deg C or more.
  std::vector<std::size_t> order(temps.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return temps[a] < temps[b]; });
  std::vector<int> soak_of(temps.size(), 0);
  std::vector<std::vector<std::size_t>> members(1);
  for (std::size_t j = 0; j < order.size(); ++j) {
    if (j > 0 && temps[order[j]] - temps[order[j - 1]] >= 3.0) members.emplace_back();
    members.back().push_back(order[j]);
    soak_of[order[j]] = static_cast<int>(members.size() - 1);
  }
  if (members.size() < 2)
    throw_at(means.label(), 0,
             fmt::format("the plateaus' temperatures ({:.2f} to {:.2f} deg C) make one soak: K(T) needs runs at two "
                         "temperatures or more, 3 deg C apart (plan --temperatures)",
                         temps[order.front()], temps[order.back()]));
  for (const auto& m : members) {
    PlateauTable t;
    t.source = means.source;
    Soak s;
    for (std::size_t k : m) t.rows.push_back(means.rows[k]), s.temp_c += temps[k];
    s.temp_c /= static_cast<double>(m.size());
    s.plateaus = m.size();
    try {
      const LinearModel fit = fit_linear(t);
      s.bias_dps = fit.bias_dps();
      s.K = fit.K();
    } catch (const Error& e) {
      throw Error(fmt::format("the soak at {:.1f} deg C ({} plateaus): {}", s.temp_c, m.size(), e.what()), e.kind());
    }
    rep.soaks.push_back(s);
  }
  const int n = static_cast<int>(rep.soaks.size());
  rep.distinct_temperatures = rep.soaks.size();
  rep.bins = rep.soaks.size();
  rep.means = means.rows.size();
  rep.span_c = temps[order.back()] - temps[order.front()];
  const double tref = 0.5 * (rep.soaks.front().temp_c + rep.soaks.back().temp_c);
  int degree = o.degree;
  if (degree < 0 && n == 2) {
    degree = 1;
    rep.warnings.push_back("two soaks: a line through them, which no held-out soak can check (three or more can)");
  } else if (degree < 0) {
    // Each soak predicted from the others: the lowest degree within 5 % of the least error.
    double best = INFINITY;
    for (int d = 0; d <= std::min(3, n - 2); ++d) {
      rep.degree_heldout_dps.push_back({d, soak_heldout(means, temps, soak_of, rep.soaks, d, tref)});
      best = std::min(best, rep.degree_heldout_dps.back().second);
    }
    degree = n >= 2 ? 1 : 0;
    for (const auto& [d, e] : rep.degree_heldout_dps)
      if (e <= 1.05 * best) {
        degree = d;
        break;
      }
  } else if (degree > n - 1) {
    rep.warnings.push_back(
        fmt::format("{} soaks determine a polynomial of degree {} at most: fitted at degree {} instead of {}", n, n - 1,
                    n - 1, degree));
    degree = n - 1;
  }
  rep.degree = degree;
  if (degree >= 1 && n >= 3) rep.soak_heldout_rate_dps = soak_heldout(means, temps, soak_of, rep.soaks, degree, tref);
  const Eigen::MatrixXd c = soak_polynomials(rep.soaks, std::vector<bool>(rep.soaks.size(), true), degree, tref);
  ThermalCorrection corr;
  corr.tref_c = tref;
  corr.tmin_c = temps[order.front()];
  corr.tmax_c = temps[order.back()];
  corr.coefficients_dps = c.topRows(3);
  corr.standard_errors_dps = Eigen::MatrixXd::Zero(3, degree + 1);
  corr.scale_coefficients = c.bottomRows(9);
  auto model = std::make_unique<ThermalModel>(std::move(corr), nullptr);
  Json soaks = Json::array();
  for (const Soak& s : rep.soaks)
    soaks.push_back(
        {{"temp_c", s.temp_c}, {"plateaus", s.plateaus}, {"bias_dps", to_json(s.bias_dps)}, {"K", to_json(s.K)}});
  model->fit_record = {{"soaks", soaks}, {"degree", degree}, {"span_c", rep.span_c}};
  if (rep.soak_heldout_rate_dps > 0) model->fit_record["soak_heldout_rate_rms_dps"] = rep.soak_heldout_rate_dps;
  if (!rep.degree_heldout_dps.empty()) {
    Json d = Json::array();
    for (const auto& [k, e] : rep.degree_heldout_dps) d.push_back({{"degree", k}, {"heldout_rate_rms_dps", e}});
    model->fit_record["degree_heldout"] = d;
  }
  if (!rep.warnings.empty()) model->fit_record["warnings"] = rep.warnings;
  // The model must read back: K(T) invertible over its range.
  model_from_json(model->to_json(), means.label());
  return {std::move(model), std::move(rep)};
}

}  // namespace gyrocal
