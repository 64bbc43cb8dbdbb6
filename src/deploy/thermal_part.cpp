// The thermal part of a C header (a thermal model, f32 and f64): its constants and curve, the
// functions (PREFIX_thermal_offset, PREFIX_compensate_t, the lag), its golden vectors over the
// temperature range and beyond it, and its self-test, after checking on this host that the
// header's own arithmetic meets the form's tolerance on every one of them.
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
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

template <class R>
std::string part_text(const ThermalCorrection& tc,
                      const Model& base,
                      const Compensator& form,
                      const std::vector<Eigen::Vector3d>& raws,
                      const ExportOptions& o,
                      const std::string& P) {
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
  s += fmt::format("static const {} {}_thermal_coef[3][{}] = {{\n", c_type<R>(), p, d + 1);
  for (int i = 0; i < 3; ++i) {
    s += "    {";
    for (int k = 0; k <= d; ++k)
      s += (k ? ", " : "") + real_text<R>(tc.coefficients_dps(i, k) - (k == 0 ? tc.zero_dps[i] : 0.0));
    s += i < 2 ? "},\n" : "}};\n\n";
  }
  const CPartNames names{p, o.numeric, "", static_cast<std::size_t>(kThermalVectors)};
  s += c_part("thermal-real", names);
  // The golden vectors: the base's raw inputs at temperatures from below the range to above it.
  std::string raw_list, temp_list, rate_list, flag_list;
  int misses = 0;
  for (int k = 0; k < kThermalVectors; ++k) {
    const Eigen::Vector3d raw = raws[static_cast<std::size_t>(k) % raws.size()];
    const R raw_r[3] = {static_cast<R>(raw[0]), static_cast<R>(raw[1]), static_cast<R>(raw[2])};
    const Eigen::Vector3d stored(static_cast<double>(raw_r[0]), static_cast<double>(raw_r[1]),
                                 static_cast<double>(raw_r[2]));
    // The temperature as the header stores it, and the library's rate there.
    const auto temp =
        static_cast<double>(static_cast<R>(tc.tmin_c - 5 + (tc.tmax_c - tc.tmin_c + 10) * k / (kThermalVectors - 1.0)));
    const Reference ref = reference(base, stored - tc.offset_dps(temp));
    // What the header computes: its offset in its own type, then the form.
    R off[3];
    offset_as_header<R>(tc, temp, off);
    double in[3], out[3];
    for (int i = 0; i < 3; ++i) in[i] = static_cast<double>(static_cast<R>(raw_r[i] - off[i]));
    const unsigned flags = form.evaluate(in, out);
    for (int i = 0; i < 3; ++i) {
      const double g = static_cast<double>(static_cast<R>(ref.rate[i]));
      const double limit =
          o.numeric == Numeric::f64 ? kF64ToleranceDps : kF32ToleranceDps + kF32RelativeTolerance * std::abs(g);
      if (!(std::abs(out[i] - g) <= limit)) ++misses;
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
  return s;
}

}  // namespace

std::string thermal_part_text(const ThermalCorrection& tc,
                              const Model& base,
                              const Compensator& form,
                              const std::vector<Eigen::Vector3d>& golden,
                              const ExportOptions& o,
                              const std::string& upper) {
  return o.numeric == Numeric::f64 ? part_text<double>(tc, base, form, golden, o, upper)
                                   : part_text<float>(tc, base, form, golden, o, upper);
}

}  // namespace gyrocal
