#include "gyrocal/models/thermal.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/plan/plan.hpp"

namespace gyrocal {

Eigen::Vector3d ThermalCorrection::bias_dps(double temp_c) const {
  const double x = std::clamp(temp_c, tmin_c, tmax_c) - tref_c;
  Eigen::Vector3d p = coefficients_dps.col(coefficients_dps.cols() - 1);
  for (Eigen::Index k = coefficients_dps.cols() - 2; k >= 0; --k) p = p * x + coefficients_dps.col(k);
  return p;
}

Eigen::Matrix3d ThermalCorrection::K(double temp_c) const {
  if (!has_scale()) return Eigen::Matrix3d::Identity();
  const double x = std::clamp(temp_c, tmin_c, tmax_c) - tref_c;
  Eigen::Matrix3d k;
  for (int e = 0; e < 9; ++e) {
    double p = scale_coefficients(e, scale_coefficients.cols() - 1);
    for (Eigen::Index c = scale_coefficients.cols() - 2; c >= 0; --c) p = p * x + scale_coefficients(e, c);
    k(e / 3, e % 3) = p;
  }
  return k;
}

double lag_step(double dt_s, double lag_s) {
  const double x = dt_s / lag_s;
  // 1 - e^-x by its series where that is exact to the last bit (x < 1e-3: the next term is below 1e-13 x).
  return x < 1e-3 ? x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0))) : -std::expm1(-x);
}

std::string ThermalState::clamp_warning(const ThermalCorrection& c, const std::string& source) const {
  if (below + above == 0) return "";
  return fmt::format(
      "{}: {} samples below the thermal model's range ({:g} deg C) and {} above it ({:g} deg C) were compensated at "
      "the range's end: the model does not know the gyro there",
      source, below, c.tmin_c, above, c.tmax_c);
}

namespace {

// g_i -= p_i(x) for every sample and the three axes, p_i of C coefficients (Horner): one pass
// over x, a loop the compiler vectorises.
template <int C>
void subtract_poly(const double (&coef)[3][8], const double* x, double* const g[3], std::size_t n) {
  double* __restrict g0 = g[0];
  double* __restrict g1 = g[1];
  double* __restrict g2 = g[2];
  for (std::size_t r = 0; r < n; ++r) {
    const double v = x[r];
    double p0 = coef[0][C - 1], p1 = coef[1][C - 1], p2 = coef[2][C - 1];
    for (int k = C - 2; k >= 0; --k) {
      p0 = p0 * v + coef[0][k];
      p1 = p1 * v + coef[1][k];
      p2 = p2 * v + coef[2][k];
    }
    g0[r] -= p0;
    g1[r] -= p1;
    g2[r] -= p2;
  }
}

void subtract_poly_any(const double (&coef)[3][8], int cols, const double* x, double* const g[3], std::size_t n) {
  switch (cols) {
    case 1:
      return subtract_poly<1>(coef, x, g, n);
    case 2:
      return subtract_poly<2>(coef, x, g, n);
    case 3:
      return subtract_poly<3>(coef, x, g, n);
    case 4:
      return subtract_poly<4>(coef, x, g, n);
    case 5:
      return subtract_poly<5>(coef, x, g, n);
    case 6:
      return subtract_poly<6>(coef, x, g, n);
    default:
      return subtract_poly<7>(coef, x, g, n);
  }
}

}  // namespace

void remove_thermal_offset(const ThermalCorrection& c,
                           const double* t_s,
                           const double* temp_c,
                           double* const g[3],
                           std::size_t n,
                           ThermalState& state) {
  if (n == 0) return;
  const int cols = static_cast<int>(c.coefficients_dps.cols());
  double coef[3][8];
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < cols; ++k) coef[i][k] = c.coefficients_dps(i, k) - (k == 0 ? c.zero_dps[i] : 0.0);
  if (!state.started) {
    state.lagged_c = temp_c[0];
    state.last_t_s = t_s != nullptr ? t_s[0] : 0.0;
    state.started = true;
  }
  // First the temperature each sample is compensated at, clamped and about tref; then the
  // polynomial, axis by axis.
  std::vector<double>& x = state.scratch;
  if (x.size() < n) x.resize(n);
  if (c.lag_s > 0) {
    double lagged = state.lagged_c, last_t = state.last_t_s, step = 0, step_dt = -1;
    for (std::size_t r = 0; r < n; ++r) {
      const double dt = t_s[r] - last_t;
      if (dt != step_dt) step_dt = dt, step = lag_step(dt, c.lag_s);  // a steady log computes it once
      lagged += step * (temp_c[r] - lagged);
      last_t = t_s[r];
      x[r] = lagged;
    }
    state.lagged_c = lagged;
    state.last_t_s = last_t;
  } else {
    std::copy(temp_c, temp_c + n, x.begin());
  }
  std::size_t below = 0, above = 0;
  for (std::size_t r = 0; r < n; ++r) {
    below += x[r] < c.tmin_c;
    above += x[r] > c.tmax_c;
    x[r] = std::clamp(x[r], c.tmin_c, c.tmax_c) - c.tref_c;
  }
  subtract_poly_any(coef, cols, x.data(), g, n);
  if (c.has_scale())  // rate = K(T)^-1 (raw - p(T)), K at each sample's (clamped) temperature
    for (std::size_t r = 0; r < n; ++r) {
      const Eigen::Vector3d v = c.K(x[r] + c.tref_c).partialPivLu().solve(Eigen::Vector3d(g[0][r], g[1][r], g[2][r]));
      for (int i = 0; i < 3; ++i) g[i][r] = v[i];
    }
  state.below += below;
  state.above += above;
}

Eigen::Vector3d rate_at_temperature_dps(const Model& model, const Eigen::Vector3d& raw_dps, double temp_c) {
  const ThermalCorrection* c = model.thermal_correction();
  if (c == nullptr) return model.rate_dps(raw_dps);
  const double t[1] = {0};
  double g[3][1] = {{raw_dps[0]}, {raw_dps[1]}, {raw_dps[2]}};
  double* gp[3] = {g[0], g[1], g[2]};
  ThermalState state;
  remove_thermal_offset(*c, t, &temp_c, gp, 1, state);  // one sample: the lag starts at it
  return model.rate_dps(Eigen::Vector3d(g[0][0], g[1][0], g[2][0]));
}

ThermalModel::ThermalModel(ThermalCorrection correction, std::unique_ptr<Model> base)
    : c_(std::move(correction)), base_(std::move(base)) {}

Eigen::Vector3d ThermalModel::rate_dps(const Eigen::Vector3d& raw_dps) const {
  return base_ ? base_->rate_dps(raw_dps) : raw_dps;
}

void ThermalModel::rate_dps_batch(const double* const in[3],
                                  double* const out[3],
                                  std::size_t n,
                                  unsigned threads) const {
  if (base_) return base_->rate_dps_batch(in, out, n, threads);
  for (int i = 0; i < 3; ++i) std::copy(in[i], in[i] + n, out[i]);
}

unsigned ThermalModel::blind_axes(const Eigen::Vector3d& raw_dps) const {
  return base_ ? base_->blind_axes(raw_dps) : 0u;
}

void ThermalModel::rate_dps_batch_flagged(
    const double* const in[3], double* const out[3], unsigned* blind, std::size_t n, unsigned threads) const {
  if (base_) return base_->rate_dps_batch_flagged(in, out, blind, n, threads);
  std::fill(blind, blind + n, 0u);
  rate_dps_batch(in, out, n, threads);
}

std::size_t ThermalModel::parameter_count() const {
  return static_cast<std::size_t>(3 * c_.coefficients_dps.cols() + c_.scale_coefficients.size()) +
         (c_.lag_s > 0 ? 1 : 0) + (base_ ? base_->parameter_count() : 0);
}

Json ThermalModel::to_json() const {
  Json t = {{"tref_c", c_.tref_c},
            {"tmin_c", c_.tmin_c},
            {"tmax_c", c_.tmax_c},
            {"lag_s", c_.lag_s},
            {"degree", c_.degree()},
            {"coefficients_dps", gyrocal::to_json(c_.coefficients_dps)},
            {"standard_errors_dps", gyrocal::to_json(c_.standard_errors_dps)}};
  Json doc = {{"format", format_tag("model", 1)}, {"type", kType}, {"thermal", t}};
  if (base_) {
    doc["thermal"]["zero_dps"] = gyrocal::to_json(c_.zero_dps);
    doc["base"] = base_->to_json();
  }
  if (c_.has_scale()) doc["thermal"]["scale_coefficients"] = gyrocal::to_json(c_.scale_coefficients);
  if (!fit_record.empty()) doc["fit"] = fit_record;
  return doc;
}

std::string ThermalModel::summary() const {
  std::string out = fmt::format("thermal bias, degree {}, about {:g} deg C, for {:g} to {:g} deg C{}\n", c_.degree(),
                                c_.tref_c, c_.tmin_c, c_.tmax_c,
                                c_.lag_s > 0 ? fmt::format(", the temperature through a {:.4g} s lag", c_.lag_s) : "");
  const char* axes = "xyz";
  for (int i = 0; i < 3; ++i) {
    out += fmt::format("  {}:", axes[i]);
    for (Eigen::Index k = 0; k < c_.coefficients_dps.cols(); ++k)
      out += c_.standard_errors_dps(i, k) > 0 ? fmt::format(" {:+.6g} (+-{:.2g}) deg/s/C^{}", c_.coefficients_dps(i, k),
                                                            c_.standard_errors_dps(i, k), k)
                                              : fmt::format(" {:+.6g} deg/s/C^{}", c_.coefficients_dps(i, k), k);
    out += "\n";
  }
  if (c_.has_scale()) {
    const Eigen::Matrix3d k = c_.K(c_.tref_c);
    out += fmt::format("  scale part: K at {:g} deg C diagonal {:.6f} {:.6f} {:.6f}; per deg C (ppm):", c_.tref_c,
                       k(0, 0), k(1, 1), k(2, 2));
    for (int i = 0; i < 3; ++i)
      out += fmt::format(" {:+.1f}",
                         c_.scale_coefficients.cols() > 1 ? 1e6 * c_.scale_coefficients(4 * i, 1) / k(i, i) : 0.0);
    out += "\n";
  }
  if (base_) out += "in front of a " + base_->type() + " model:\n" + base_->summary();
  return out;
}

std::unique_ptr<Model> ThermalModel::read(const Json& doc, const std::string& source) {
  const JsonObject o(doc, source);
  const JsonObject t = o.object("thermal");
  ThermalCorrection c;
  const auto temperature = [&](const char* key) {
    const double v = t.number(key);
    if (!(v >= kMinAmbientC && v <= kMaxAmbientC))
      t.fail(key, fmt::format("a temperature from {:g} to {:g} deg C", kMinAmbientC, kMaxAmbientC));
    return v;
  };
  c.tref_c = temperature("tref_c");
  c.tmin_c = temperature("tmin_c");
  c.tmax_c = temperature("tmax_c");
  if (!(c.tmin_c < c.tmax_c)) t.fail("tmax_c", "a temperature above tmin_c");
  c.lag_s = t.non_negative_or("lag_s", 0);
  if (!(c.lag_s <= 1e5)) t.fail("lag_s", "a lag from 0 to 1e5 s");
  const auto degree = static_cast<Eigen::Index>(t.integer_in("degree", 0, 6));
  c.coefficients_dps = t.matrix("coefficients_dps", 3, degree + 1);
  c.standard_errors_dps = t.has("standard_errors_dps") ? t.matrix("standard_errors_dps", 3, degree + 1)
                                                       : Eigen::MatrixXd::Zero(3, degree + 1);
  if (t.has("scale_coefficients")) {
    c.scale_coefficients = t.matrix("scale_coefficients", 9, degree + 1);
    if (o.has("base")) t.fail("scale_coefficients", "no scale part in front of a \"base\" model");
    for (int k = 0; k <= 16; ++k)
      require_invertible(c.K(c.tmin_c + (c.tmax_c - c.tmin_c) * k / 16.0), source,
                         fmt::format("thermal scale part at {:g} deg C", c.tmin_c + (c.tmax_c - c.tmin_c) * k / 16.0));
  }
  std::unique_ptr<Model> base;
  if (o.has("base")) {
    const Json& b = doc.at("base");
    if (b.is_object() && b.contains("type") && b["type"] == kType)
      o.fail("base", "a model without a thermal part of its own");
    base = model_from_json(b, source + " (its \"base\")");
    c.zero_dps = t.vector3("zero_dps");
  } else if (t.has("zero_dps") && !t.vector3("zero_dps").isZero()) {
    t.fail("zero_dps", "no zero-rate output without a \"base\" model");
  }
  // The polynomial must give finite offsets over its range (huge coefficients overflow).
  for (int k = 0; k <= 16; ++k)
    if (!c.bias_dps(c.tmin_c + (c.tmax_c - c.tmin_c) * k / 16.0).allFinite())
      t.fail("coefficients_dps", "coefficients whose bias is finite over [tmin_c, tmax_c]");
  auto model = std::make_unique<ThermalModel>(std::move(c), std::move(base));
  if (o.has("fit")) model->fit_record = doc.at("fit");
  return model;
}

Eigen::Vector3d zero_rate_raw_dps(const Model& model) {
  if (const std::optional<Eigen::Vector3d> x = solve_zero_rate_dps(model)) return *x;
  throw Error(
      "the base model has no raw output it maps to zero rate that Newton's method finds: it cannot carry a "
      "thermal part");
}

}  // namespace gyrocal
