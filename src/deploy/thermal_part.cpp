// The thermal part of a C header (a thermal model, in every numeric form): its constants and curve
// (and K(T) for a model with a scale part), the functions (PREFIX_compensate_t or, in q31,
// PREFIX_compensate_t_q, and the lag), its golden vectors over the temperature range and beyond
// it, and its self-test, after checking on this host that the header's own arithmetic meets the
// form's tolerance on every one of them. q31 runs the runtime's q_thermal kernel (kernels_fixed.inc)
// here as on the chip.
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/thermal.hpp"

#include "export_internal.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

constexpr int kThermalVectors = 24;
// The lag's self-test: from one temperature to another, in steps of a typical interval.
constexpr double kLagFromC = 10, kLagToC = 40, kLagDtS = 0.01;
constexpr unsigned kLagSteps = 3000;

// The header's arithmetic, in its own type: the offset at a temperature, and the lag.
template <class R>
void offset_as_header(const ThermalCorrection& tc, double temp_c, R out[3]) {
  R x = static_cast<R>(temp_c);
  const auto lo = static_cast<R>(tc.tmin_c), hi = static_cast<R>(tc.tmax_c);
  if (!(x >= lo)) x = lo;
  if (x > hi) x = hi;
  x -= static_cast<R>(tc.tref_c);
  const int d = tc.degree();
  for (int i = 0; i < 3; ++i) {
    const auto coef = [&](int k) {
      return static_cast<R>(tc.coefficients_dps(i, k) - (k == 0 ? tc.zero_dps[i] : 0.0));
    };
    R p = coef(d);
    for (int k = d - 1; k >= 0; --k) p = p * x + coef(k);
    out[i] = p;
  }
}

// K(T) and the solve as the header computes them: rate = adj(K) d / det K.
template <class R>
unsigned scale_as_header(const ThermalCorrection& tc, double temp_c, const R d[3], R rate[3]) {
  R x = static_cast<R>(temp_c);
  const auto lo = static_cast<R>(tc.tmin_c), hi = static_cast<R>(tc.tmax_c);
  if (!(x >= lo)) x = lo;
  if (x > hi) x = hi;
  x -= static_cast<R>(tc.tref_c);
  const Eigen::Index last = tc.scale_coefficients.cols() - 1;
  R k[9];
  for (int e = 0; e < 9; ++e) {
    R p = static_cast<R>(tc.scale_coefficients(e, last));
    for (Eigen::Index j = last - 1; j >= 0; --j) p = p * x + static_cast<R>(tc.scale_coefficients(e, j));
    k[e] = p;
  }
  const R c[9] = {k[4] * k[8] - k[5] * k[7], k[2] * k[7] - k[1] * k[8], k[1] * k[5] - k[2] * k[4],
                  k[5] * k[6] - k[3] * k[8], k[0] * k[8] - k[2] * k[6], k[2] * k[3] - k[0] * k[5],
                  k[3] * k[7] - k[4] * k[6], k[1] * k[6] - k[0] * k[7], k[0] * k[4] - k[1] * k[3]};
  const R det = k[0] * c[0] + k[1] * c[3] + k[2] * c[6];
  if (!(det > 0 || det < 0)) {
    for (int i = 0; i < 3; ++i) rate[i] = d[i];
    return rt::kOutOfRange;
  }
  for (int i = 0; i < 3; ++i) rate[i] = (c[3 * i] * d[0] + c[3 * i + 1] * d[1] + c[3 * i + 2] * d[2]) / det;
  return 0u;
}

template <class R>
R lag_as_header(double lag_s) {
  R x = lag_s > 0 ? static_cast<R>(kLagDtS) / static_cast<R>(lag_s) : static_cast<R>(1e30);
  const auto series = [](R v) {  // 1 - e^-v, less its last term's error
    return v * (1 - v * (static_cast<R>(0.5) - v * (static_cast<R>(1.0 / 6) -
                                                    v * (static_cast<R>(1.0 / 24) - v * static_cast<R>(1.0 / 120)))));
  };
  R step = 0;
  if (x > static_cast<R>(1e6)) {
    step = 1;
  } else if (x <= static_cast<R>(0.0625)) {
    step = series(x);
  } else {
    int n = 0;
    while (x > static_cast<R>(0.0625) && n < 40) x *= static_cast<R>(0.5), ++n;
    R e = 1 - series(x);
    while (n-- > 0) e *= e;
    step = 1 - e;
  }
  R hi = static_cast<R>(kLagFromC), lo = 0;
  for (unsigned k = 0; k < kLagSteps; ++k) {
    const R inc = step * ((static_cast<R>(kLagToC) - hi) - lo);
    const R sum = hi + inc;
    lo += inc - (sum - hi);
    hi = sum;
  }
  return hi + lo;
}

// What the header computes for one sample: its offset in its own type, then the form or K(T)'s solve.
template <class R>
unsigned real_header(
    const ThermalCorrection& tc, const Compensator& form, const R raw[3], double temp_c, double out[3]) {
  R off[3], d[3], rate[3];
  offset_as_header<R>(tc, temp_c, off);
  double in[3];
  for (int i = 0; i < 3; ++i) in[i] = static_cast<double>(d[i] = static_cast<R>(raw[i] - off[i]));
  if (!tc.has_scale()) return form.evaluate(in, out);
  const unsigned flags = scale_as_header<R>(tc, temp_c, d, rate);
  for (int i = 0; i < 3; ++i) out[i] = static_cast<double>(rate[i]);
  return flags;
}

// The library's: the same lag stepped in double by lag_step.
double lag_reference(double lag_s) {
  if (!(lag_s > 0)) return kLagToC;
  const double step = lag_step(kLagDtS, lag_s);
  double lagged = kLagFromC;
  for (unsigned k = 0; k < kLagSteps; ++k) lagged += step * (kLagToC - lagged);
  return lagged;
}

template <class R>
std::string real_text(double v) {
  return c_real(static_cast<R>(v));
}

// The library's rate and flags of one raw output held at one temperature: the whole model's rate,
// the base's flags.
Reference thermal_reference(const Model& whole, const Model& base, const Eigen::Vector3d& raw, double temp_c) {
  const ThermalCorrection& tc = *whole.thermal_correction();
  const bool blind = !tc.has_scale() && base.reports_blind();
  return {rate_at_temperature_dps(whole, raw, temp_c), blind ? base.blind_axes(raw - tc.offset_dps(temp_c)) : 0u};
}

// The golden temperatures: from 5 C below the range to 5 C above it.
double golden_temp_c(const ThermalCorrection& tc, int k) {
  return tc.tmin_c - 5 + (tc.tmax_c - tc.tmin_c + 10) * k / (kThermalVectors - 1.0);
}

// What each form's part is made from: the whole model and its thermal part, the header's model and
// its form, the golden raw inputs, the options and the prefix in capitals.
struct PartArgs {
  const Model& whole;
  const ThermalCorrection& tc;
  const Model& base;
  const Compensator& form;
  const std::vector<Eigen::Vector3d>& raws;
  const ExportOptions& o;
  const std::string& P;
};

template <class R>
std::string coefficient_table(const std::string& name, const Eigen::MatrixXd& c, const Eigen::Vector3d* less) {
  std::string s = fmt::format("static const {} {}[{}][{}] = {{\n", c_type<R>(), name, c.rows(), c.cols());
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    s += "    {";
    for (Eigen::Index k = 0; k < c.cols(); ++k)
      s += (k ? ", " : "") + real_text<R>(c(i, k) - (k == 0 && less != nullptr ? (*less)[i] : 0.0));
    s += i + 1 < c.rows() ? "},\n" : "}};\n\n";
  }
  return s;
}

template <class R>
ThermalPart part_text(const PartArgs& a) {
  const auto& [whole, tc, base, form, raws, o, P] = a;
  const std::string& p = o.prefix;
  const int d = tc.degree();
  std::string s = "/* ---- the thermal part: the bias against temperature (gyrocal fit --thermal) ---- */\n\n";
  s += fmt::format("#define {}_THERMAL_DEGREE {}\n", P, d);
  s += fmt::format("#define {}_THERMAL_TREF_C {}\n", P, real_text<R>(tc.tref_c));
  s += fmt::format("#define {}_THERMAL_TMIN_C {}\n", P, real_text<R>(tc.tmin_c));
  s += fmt::format("#define {}_THERMAL_TMAX_C {}\n", P, real_text<R>(tc.tmax_c));
  s += fmt::format("#define {}_THERMAL_LAG_S {} /* 0: the sensor's temperature as it is */\n", P,
                   real_text<R>(tc.lag_s));
  s += fmt::format("/* per axis, deg/s per (T - TREF)^k, k = 0..{}: the bias less the base's zero-rate output */\n", d);
  s += coefficient_table<R>(p + "_thermal_coef", tc.coefficients_dps, &tc.zero_dps);
  const bool scale = tc.has_scale();
  if (scale) {
    s += fmt::format("#define {}_THERMAL_SCALE_DEGREE {}\n", P, tc.scale_coefficients.cols() - 1);
    s += "/* K(i, j) at row 3 i + j, per (T - TREF)^k: rate = K(T)^-1 (raw - p(T)) */\n";
    s += coefficient_table<R>(p + "_thermal_scale_coef", tc.scale_coefficients, nullptr);
  }
  const CPartNames names{p, o.numeric, "", static_cast<std::size_t>(kThermalVectors)};
  s += c_part("thermal-real", names) + c_part(scale ? "thermal-scale-real" : "thermal-base-real", names) +
       c_part("thermal-lag-real", names);
  // The golden vectors: the base's raw inputs at temperatures from below the range to above it.
  std::string raw_list, temp_list, rate_list, flag_list;
  int misses = 0;
  ThermalPart part{{}, kThermalVectors, 0};
  for (int k = 0; k < kThermalVectors; ++k) {
    const Eigen::Vector3d raw = raws[static_cast<std::size_t>(k) % raws.size()];
    const R raw_r[3] = {static_cast<R>(raw[0]), static_cast<R>(raw[1]), static_cast<R>(raw[2])};
    const Eigen::Vector3d stored(static_cast<double>(raw_r[0]), static_cast<double>(raw_r[1]),
                                 static_cast<double>(raw_r[2]));
    // The temperature as the header stores it, and the library's rate there.
    const auto temp = static_cast<double>(static_cast<R>(golden_temp_c(tc, k)));
    const Reference ref = thermal_reference(whole, base, stored, temp);
    double out[3];
    const unsigned flags = real_header<R>(tc, form, raw_r, temp, out);
    for (int i = 0; i < 3; ++i) {
      const double g = static_cast<double>(static_cast<R>(ref.rate[i]));
      const double limit =
          o.numeric == Numeric::f64 ? kF64ToleranceDps : kF32ToleranceDps + kF32RelativeTolerance * std::abs(g);
      if (!(std::abs(out[i] - g) <= limit)) ++misses;
      part.max_error = std::max(part.max_error, std::abs(out[i] - ref.rate[i]));
    }
    if (flags != ref.flags) ++misses;
    raw_list += fmt::format("    {{{}, {}, {}}},\n", c_real(raw_r[0]), c_real(raw_r[1]), c_real(raw_r[2]));
    temp_list += (k ? ", " : "") + real_text<R>(temp);
    rate_list += fmt::format("    {{{}, {}, {}}},\n", real_text<R>(ref.rate[0]), real_text<R>(ref.rate[1]),
                             real_text<R>(ref.rate[2]));
    flag_list += fmt::format("{}{}u", k ? ", " : "", ref.flags);
  }
  const double lag_ref = lag_reference(tc.lag_s);
  const double lag_tolerance = o.numeric == Numeric::f64 ? 1e-9 : 1e-4;
  if (!(std::abs(static_cast<double>(lag_as_header<R>(tc.lag_s)) - lag_ref) <= lag_tolerance)) ++misses;
  if (misses > 0)
    throw Error(
        fmt::format("the {} form of this thermal model misses its tolerance on {} of its {} thermal golden "
                    "values: nothing written{}",
                    to_string(o.numeric), misses, 3 * kThermalVectors + 1,
                    o.numeric == Numeric::f32 ? " (use --numeric f64)" : ""));
  s += fmt::format("\nstatic const {} {}_thermal_golden_raw_dps[{}][3] = {{\n{}}};\n", c_type<R>(), p, kThermalVectors,
                   raw_list);
  s += fmt::format("static const {} {}_thermal_golden_temp_c[{}] = {{{}}};\n", c_type<R>(), p, kThermalVectors,
                   temp_list);
  s += fmt::format("static const {} {}_thermal_golden_rate_dps[{}][3] = {{\n{}}};\n", c_type<R>(), p, kThermalVectors,
                   rate_list);
  s += fmt::format("static const uint8_t {}_thermal_golden_flags[{}] = {{{}}};\n", p, kThermalVectors, flag_list);
  s += fmt::format("#define {}_THERMAL_LAG_TEST_FROM_C {}\n#define {}_THERMAL_LAG_TEST_TO_C {}\n", P,
                   real_text<R>(kLagFromC), P, real_text<R>(kLagToC));
  s += fmt::format("#define {}_THERMAL_LAG_TEST_DT_S {}\n#define {}_THERMAL_LAG_TEST_STEPS {}u\n", P,
                   real_text<R>(kLagDtS), P, kLagSteps);
  s += fmt::format("#define {}_THERMAL_LAG_TEST_C {} /* the library's lag after those steps */\n", P,
                   real_text<R>(lag_ref));
  s += fmt::format("#define {}_THERMAL_LAG_TOLERANCE_C {}\n\n", P, real_text<R>(lag_tolerance));
  s += c_part("thermal-self-test-real", names);
  part.text = std::move(s);
  return part;
}

// ---------------------------------------------------------------- q31

constexpr double kLagTestDtUs = kLagDtS * 1e6;
constexpr int kLagToleranceQ = 2;  // 2^-16 deg C

// The q31 thermal part's data (rt::q31::q_thermal_model) and the tables it points into.
struct QThermal {
  rt::q31::q_thermal_model m{};
  std::vector<std::int64_t> coef, scale_coef;
};

static_assert(in_order({offsetof(rt::q31::q_thermal_model, tmin), offsetof(rt::q31::q_thermal_model, tmax),
                        offsetof(rt::q31::q_thermal_model, tref), offsetof(rt::q31::q_thermal_model, u_bits),
                        offsetof(rt::q31::q_thermal_model, terms), offsetof(rt::q31::q_thermal_model, coef),
                        offsetof(rt::q31::q_thermal_model, scale_terms), offsetof(rt::q31::q_thermal_model, scale_coef),
                        offsetof(rt::q31::q_thermal_model, k_ref_inv), offsetof(rt::q31::q_thermal_model, raw),
                        offsetof(rt::q31::q_thermal_model, w_limit), offsetof(rt::q31::q_thermal_model, lag_us)}),
              "q_part_text writes the fields of q_thermal_model in another order");

std::int32_t temp_q16(double temp_c) { return round_to_i32(std::ldexp(temp_c, 16), "a temperature in 2^-16 deg C"); }

// Each polynomial of c (a row) in u = (T - tref) / 2^u_bits, times unit (in units of 2^-bits),
// refused when its terms could sum to limit or more.
std::vector<std::int64_t> q_polys(const Eigen::MatrixXd& c,
                                  const Eigen::VectorXd& less,
                                  double unit,
                                  int bits,
                                  unsigned u_bits,
                                  double limit,
                                  const char* what) {
  std::vector<std::int64_t> out;
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    double sum = 0;
    for (Eigen::Index k = 0; k < c.cols(); ++k) {
      const double v =
          (c(i, k) - (k == 0 ? less[i] : 0.0)) * unit * std::ldexp(1.0, static_cast<int>(u_bits) * static_cast<int>(k));
      sum += std::abs(v);
      out.push_back(round_to_i64(std::ldexp(v, bits), what));
    }
    if (!(sum < limit))
      throw Error(fmt::format("the q31 form cannot hold this thermal model: its {} reaches {:.4g}, above {:.4g}", what,
                              sum, limit));
  }
  return out;
}

QThermal q_thermal(const ThermalCorrection& tc, double lsb) {
  QThermal q;
  rt::q31::q_thermal_model& m = q.m;
  m.tmin = temp_q16(tc.tmin_c);
  m.tmax = temp_q16(tc.tmax_c);
  m.tref = temp_q16(tc.tref_c);
  const double reach_c = std::max({std::abs(tc.tmin_c - tc.tref_c), std::abs(tc.tmax_c - tc.tref_c), 1.0});
  m.u_bits = static_cast<unsigned>(std::ceil(std::log2(reach_c + 1.0 / 65536)));
  q.coef = q_polys(tc.coefficients_dps, tc.zero_dps, lsb, 20, m.u_bits, 16384, "thermal offset in counts");
  m.terms = static_cast<unsigned>(tc.coefficients_dps.cols());
  m.coef = q.coef.data();
  m.raw = make_affine(Eigen::Matrix3d::Identity() / lsb, Eigen::Vector3d::Zero(), 20);
  m.w_limit = (std::int64_t{1} << 31) - 1;
  m.lag_us = round_to_i64(tc.lag_s * 1e6, "the lag in microseconds");
  if (tc.has_scale()) {
    if (32768 / lsb > 2047)
      throw Error(
          fmt::format("the q31 form of a scale part holds rates to 2047 deg/s; at {:g} LSB/(deg/s) the int16 "
                      "full scale is {:.6g} deg/s: use --numeric f32",
                      lsb, 32768 / lsb));
    // Each row of K(T) below 1.9 in all: with |w| < 2^31 its products stay below 2^62.
    Eigen::MatrixXd rows(3, tc.scale_coefficients.cols());
    for (int i = 0; i < 3; ++i) rows.row(i) = tc.scale_coefficients.middleRows(3 * i, 3).cwiseAbs().colwise().sum();
    (void)q_polys(rows, Eigen::VectorXd::Zero(3), 1, 30, m.u_bits, 1.9, "row of K(T)");
    q.scale_coef = q_polys(tc.scale_coefficients, Eigen::VectorXd::Zero(9), 1, 30, m.u_bits, 1.9, "entry of K(T)");
    m.scale_terms = static_cast<unsigned>(tc.scale_coefficients.cols());
    m.scale_coef = q.scale_coef.data();
    const Eigen::Matrix3d inv = inverse(tc.K(tc.tref_c));
    // below 2 in each row: its products with a residual below 2^33 stay under 2^62
    if (!(inv.cwiseAbs().rowwise().sum().maxCoeff() < 2))
      throw Error(
          fmt::format("the q31 form cannot hold this thermal model: a row of K(tref)^-1 sums to {:.4g}, "
                      "above 2: use --numeric f32",
                      inv.cwiseAbs().rowwise().sum().maxCoeff()));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m.k_ref_inv[3 * r + c] = round_to_i32(std::ldexp(inv(r, c), 28), "K(tref)^-1");
  }
  return q;
}

// What the q31 header computes for one sample: the kernel's offset, then the base on the counts
// less it, or K(T)'s solve.
unsigned q_header(
    const QThermal& q, const Compensator& form, const std::int16_t c[3], std::int32_t temp, std::int32_t out[3]) {
  if (q.m.scale_terms > 0) return rt::q31::q_thermal_scale(&q.m, c, temp, out);
  std::int64_t off[3];
  rt::q31::q_thermal_offset(&q.m, temp, off);
  return form.evaluate_q_less(c, off, out);
}

std::string q_definitions(const QThermal& q, const std::string& p, const std::string& P, const ThermalCorrection& tc) {
  const rt::q31::q_thermal_model& m = q.m;
  std::string s;
  s += fmt::format("#define {}_THERMAL_LAG_US {} /* 0: the sensor's temperature as it is */\n", P, c_i64(m.lag_us));
  s += fmt::format(
      "/* per axis, 2^-20 counts per u^k, u = (T - {:g} C) / {} C, k = 0..{}: the bias less the base's "
      "zero-rate output */\n",
      tc.tref_c, 1u << m.u_bits, m.terms - 1);
  s += fmt::format("static const int64_t {}_thermal_coef[{}] = {};\n", p, q.coef.size(),
                   i64s(q.coef.data(), q.coef.size()));
  if (m.scale_terms > 0)
    s += fmt::format("/* K(i, j) at 3 i + j, Q30 per u^k */\nstatic const int64_t {}_thermal_scale_coef[{}] = {};\n", p,
                     q.scale_coef.size(), i64s(q.scale_coef.data(), q.scale_coef.size()));
  s += fmt::format(
      "/* {:g} to {:g} C about {:g} C, in 2^-16 deg C */\nstatic const {}_q_thermal_model {}_thermal = {{{}, {}, {}, "
      "{}u, "
      "{}u, {}_thermal_coef, {}u, {}, {}, {}, {}, {}}};\n\n",
      tc.tmin_c, tc.tmax_c, tc.tref_c, p, p, c_i32(m.tmin), c_i32(m.tmax), c_i32(m.tref), m.u_bits, m.terms, p,
      m.scale_terms, m.scale_terms > 0 ? p + "_thermal_scale_coef" : std::string("0"), i32s(m.k_ref_inv, 9),
      affine_init(m.raw), c_i64(m.w_limit), c_i64(m.lag_us));
  return s;
}

ThermalPart q_part_text(const PartArgs& a) {
  const auto& [whole, tc, base, form, raws, o, P] = a;
  const std::string& p = o.prefix;
  const double lsb = o.lsb_per_dps;
  const QThermal q = q_thermal(tc, lsb);
  std::string s = "/* ---- the thermal part: the bias against temperature (gyrocal fit --thermal) ---- */\n\n";
  s += fmt::format("#define {}_THERMAL_DEGREE {}\n#define {}_TEMP_FRACTION_BITS 16 /* temp = temp_c * 65536 */\n", P,
                   tc.degree(), P);
  s += q_definitions(q, p, P, tc);
  const CPartNames names{p, o.numeric, form.kernel(), static_cast<std::size_t>(kThermalVectors)};
  const bool scale = tc.has_scale();
  s += c_part(scale ? "thermal-scale-fixed" : "thermal-base-fixed", names) + c_part("thermal-lag-fixed", names);
  std::string raw_list, temp_list, rate_list, flag_list;
  int misses = 0;
  ThermalPart part{{}, kThermalVectors, 0};
  for (int k = 0; k < kThermalVectors; ++k) {
    const Eigen::Vector3d raw = raws[static_cast<std::size_t>(k) % raws.size()];
    const std::int16_t c[3] = {to_counts(raw[0], lsb), to_counts(raw[1], lsb), to_counts(raw[2], lsb)};
    const std::int32_t t = temp_q16(golden_temp_c(tc, k));
    const Reference ref = thermal_reference(whole, base, Eigen::Vector3d(c[0], c[1], c[2]) / lsb,
                                            std::ldexp(static_cast<double>(t), -16));
    std::int32_t out[3];
    const unsigned flags = q_header(q, form, c, t, out);
    std::int64_t g[3];
    for (int i = 0; i < 3; ++i) {
      g[i] = round_to_i64(std::ldexp(ref.rate[i], 16), "a golden rate");
      if (!(std::abs(static_cast<double>(out[i] - g[i])) <= 1)) ++misses;
      part.max_error = std::max(part.max_error, std::abs(out[i] - std::ldexp(ref.rate[i], 16)));
    }
    if (flags != ref.flags) ++misses;
    raw_list += fmt::format("    {{{}, {}, {}}},\n", c[0], c[1], c[2]);
    temp_list += (k ? ", " : "") + c_i32(t);
    rate_list += fmt::format("    {{{}, {}, {}}},\n", c_i64(g[0]), c_i64(g[1]), c_i64(g[2]));
    flag_list += fmt::format("{}{}u", k ? ", " : "", ref.flags);
  }
  // The lag on this host, by the kernel the header carries.
  rt::q31::q_thermal_lag lag{};
  rt::q31::q_thermal_lag_start(&q.m, &lag, temp_q16(kLagFromC), static_cast<std::uint32_t>(kLagTestDtUs));
  for (unsigned k = 0; k < kLagSteps; ++k) (void)rt::q31::q_thermal_lag_update(&lag, temp_q16(kLagToC));
  const std::int32_t lag_want = temp_q16(lag_reference(tc.lag_s));
  if (!(std::abs(rt::q31::q_shift(lag.lagged, 32u) - lag_want) <= kLagToleranceQ)) ++misses;
  if (misses > 0)
    throw Error(
        fmt::format("the q31 form of this thermal model misses its tolerance on {} of its {} thermal golden "
                    "values: nothing written (use --numeric f32)",
                    misses, 3 * kThermalVectors + 1));
  s +=
      fmt::format("\nstatic const int16_t {}_thermal_golden_counts[{}][3] = {{\n{}}};\n", p, kThermalVectors, raw_list);
  s += fmt::format("static const int32_t {}_thermal_golden_temp[{}] = {{{}}};\n", p, kThermalVectors, temp_list);
  s += fmt::format("static const int64_t {}_thermal_golden_rate[{}][3] = {{\n{}}};\n", p, kThermalVectors, rate_list);
  s += fmt::format("static const uint8_t {}_thermal_golden_flags[{}] = {{{}}};\n", p, kThermalVectors, flag_list);
  s += fmt::format("#define {}_THERMAL_LAG_TEST_FROM {}\n#define {}_THERMAL_LAG_TEST_TO {}\n", P,
                   c_i32(temp_q16(kLagFromC)), P, c_i32(temp_q16(kLagToC)));
  s += fmt::format("#define {}_THERMAL_LAG_TEST_DT_US {}u\n#define {}_THERMAL_LAG_TEST_STEPS {}u\n", P,
                   static_cast<unsigned>(kLagTestDtUs), P, kLagSteps);
  s += fmt::format("#define {}_THERMAL_LAG_TEST {} /* the library's lag after those steps, 2^-16 deg C */\n", P,
                   c_i32(lag_want));
  s += fmt::format("#define {}_THERMAL_LAG_TOLERANCE {}\n\n", P, kLagToleranceQ);
  s += c_part("thermal-self-test-fixed", names);
  part.text = std::move(s);
  return part;
}

}  // namespace

ThermalPart thermal_part_text(const Model& whole,
                              const Model& base,
                              const Compensator& form,
                              const std::vector<Eigen::Vector3d>& golden,
                              const ExportOptions& o,
                              const std::string& upper) {
  const PartArgs a{whole, *whole.thermal_correction(), base, form, golden, o, upper};
  if (o.numeric == Numeric::q31) return q_part_text(a);
  return o.numeric == Numeric::f64 ? part_text<double>(a) : part_text<float>(a);
}

struct ThermalHeader::Data {
  std::unique_ptr<Model> identity;
  const Model* base = nullptr;
  const ThermalCorrection* tc = nullptr;
  std::unique_ptr<Compensator> form;
  QThermal q;
};

ThermalHeader::ThermalHeader(const Model& whole, const ExportOptions& o) : d_(std::make_unique<Data>()), o_(o) {
  d_->tc = whole.thermal_correction();
  if (d_->tc == nullptr) throw Error("internal: ThermalHeader of a model without a thermal part");
  const auto* thermal = dynamic_cast<const ThermalModel*>(&whole);
  if (thermal == nullptr || thermal->base() == nullptr) {
    d_->identity = std::make_unique<LinearModel>(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
    d_->base = d_->identity.get();
  } else {
    d_->base = thermal->base();
  }
  d_->form = make_compensator(*d_->base, o);
  if (o.numeric == Numeric::q31) d_->q = q_thermal(*d_->tc, o.lsb_per_dps);
}

ThermalHeader::~ThermalHeader() = default;

const Model& ThermalHeader::base() const { return *d_->base; }

unsigned ThermalHeader::evaluate(const double raw_dps[3], double temp_c, double rate_dps[3]) const {
  if (o_.numeric == Numeric::f64) return real_header<double>(*d_->tc, *d_->form, raw_dps, temp_c, rate_dps);
  if (o_.numeric == Numeric::f32) {
    const float raw[3] = {to_real<float>(raw_dps[0]), to_real<float>(raw_dps[1]), to_real<float>(raw_dps[2])};
    return real_header<float>(*d_->tc, *d_->form, raw, static_cast<float>(temp_c), rate_dps);
  }
  throw Error("internal: the q31 thermal header evaluates counts (evaluate_q)");
}

unsigned ThermalHeader::evaluate_q(const std::int16_t raw_counts[3], std::int32_t temp, std::int32_t rate[3]) const {
  if (o_.numeric != Numeric::q31) throw Error("internal: a floating-point thermal header has no evaluate_q");
  return q_header(d_->q, *d_->form, raw_counts, temp, rate);
}

}  // namespace gyrocal
