// The accelerometer part of a hand-held calibration's C header: f = K_a^-1 (a - b_a) by the
// runtime's linear kernel (and q31 from int16 counts), the gyro's g-sensitivity removed with it,
// its golden vectors and self-test.
#include "gyrocal/core/units.hpp"
#include "gyrocal/models/linear.hpp"

#include "export_internal.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

// The specific force a floating-point form computes for one raw accelerometer vector, m/s^2, by
// the runtime's linear kernel.
template <class R>
typename Rt<R>::LinearModelData accel_data(const AccelCorrection& a) {
  typename Rt<R>::LinearModelData m{};
  put3(m.bias_dps, a.bias_mps2);
  put9(m.k_inv_minus_identity, a.K_inv - Eigen::Matrix3d::Identity());
  return m;
}

template <class R>
Eigen::Vector3d accel_form(const AccelCorrection& a, const Eigen::Vector3d& raw) {
  const typename Rt<R>::LinearModelData m = accel_data<R>(a);
  const R in[3] = {to_real<R>(raw[0]), to_real<R>(raw[1]), to_real<R>(raw[2])};
  R out[3];
  Rt<R>::run(&m, in, out);
  return {out[0], out[1], out[2]};
}

template <class R>
std::string accel_init(const AccelCorrection& a) {
  const typename Rt<R>::LinearModelData m = accel_data<R>(a);
  return fmt::format("{{{}, {}}}", reals(m.bias_dps, 3), reals(m.k_inv_minus_identity, 9));
}

template <class R>
std::string g_init(const AccelCorrection& a) {
  R g[9];
  put9(g, a.g_sensitivity_dps_per_mps2);
  return reals(g, 9);
}

// Counts to 2^-16 m/s^2: the fixed-point affine map of the q31 form.
rt::q31::q_linear_model q_accel_model(const AccelCorrection& a, double lsb_per_g) {
  rt::q31::q_linear_model m{};
  m.map = make_affine(a.K_inv * (kStandardGravity / lsb_per_g), a.K_inv * a.bias_mps2, kQ31RateFractionBits);
  return m;
}

std::int16_t accel_counts(double a_mps2, double lsb_per_g) {
  return saturate_int16(a_mps2 / kStandardGravity * lsb_per_g);
}

// The accelerometer inputs as the form sees them: m/s^2, or with q31 the int16 counts at
// --accel-lsb-per-g.
struct AccelInputs {
  const ExportOptions& o;
  void counts_of(const Eigen::Vector3d& raw, std::int16_t c[3]) const {
    for (int i = 0; i < 3; ++i) c[i] = accel_counts(raw[i], o.accel_lsb_per_g);
  }
  Eigen::Vector3d seen(const Eigen::Vector3d& raw) const {
    if (o.numeric != Numeric::q31) return raw;
    std::int16_t c[3];
    counts_of(raw, c);
    return Eigen::Vector3d(c[0], c[1], c[2]) * (kStandardGravity / o.accel_lsb_per_g);
  }
};

// The accelerometer part's golden vectors and self-test (and the g-sensitivity's, when removed).
std::string accel_self_test_text(const LinearModel& model,
                                 const ExportOptions& o,
                                 const std::vector<Eigen::Vector3d>& golden) {
  const AccelCorrection& a = *model.accel_correction();
  const std::string& p = o.prefix;
  const bool q = o.numeric == Numeric::q31;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  const AccelInputs in{o};
  const auto counts_of = [&](const Eigen::Vector3d& raw, std::int16_t c[3]) { in.counts_of(raw, c); };
  const auto seen = [&](const Eigen::Vector3d& raw) { return in.seen(raw); };
  std::string s;
  std::string raw_list, out_list;
  for (std::size_t k = 0; k < golden.size(); ++k) {
    const char* sep = k ? ",\n    " : "    ";
    const Eigen::Vector3d x = seen(golden[k]);
    if (q) {
      std::int16_t c16[3];
      counts_of(golden[k], c16);
      const Eigen::Vector3d f = a.specific_force_mps2(x);
      const std::int32_t c[3] = {c16[0], c16[1], c16[2]};
      std::int64_t e[3];
      for (int i = 0; i < 3; ++i) e[i] = std::llround(std::ldexp(f[i], kQ31RateFractionBits));
      raw_list += sep + i32s(c, 3);
      out_list += sep + i64s(e, 3);
    } else if (o.numeric == Numeric::f32) {
      const float in[3] = {to_real<float>(x[0]), to_real<float>(x[1]), to_real<float>(x[2])};
      const Eigen::Vector3d f = a.specific_force_mps2(Eigen::Vector3d(in[0], in[1], in[2]));
      const float out[3] = {real_of<float>(f[0]), real_of<float>(f[1]), real_of<float>(f[2])};
      raw_list += sep + reals(in, 3);
      out_list += sep + reals(out, 3);
    } else {
      const Eigen::Vector3d f = a.specific_force_mps2(x);
      raw_list += sep + reals(x.data(), 3);
      out_list += sep + reals(f.data(), 3);
    }
  }
  const std::size_t n = golden.size();
  const CPartNames names{p, o.numeric, "", n};
  if (q) {
    s += fmt::format("static const int16_t {}_accel_golden_counts[{}][3] = {{\n{}}};\n", p, n, raw_list);
    s += fmt::format("static const int64_t {}_accel_golden_force[{}][3] = {{\n{}}};\n\n", p, n, out_list);
    return s + c_part("accel-self-test-fixed", names) + c_part("accel-self-test-end", names);
  }
  if (a.has_g_sensitivity) {
    // The g-sensitivity's vectors: a raw gyro output beside each face's accelerometer vector.
    std::string g_raw, g_rate;
    for (std::size_t k = 1; k < n; ++k) {
      const Eigen::Vector3d w(30.0 * static_cast<double>(k), -20.0, 10.0 * static_cast<double>(k % 3));
      const Eigen::Vector3d raw = model.bias_dps() + model.K() * w;
      const bool f64 = o.numeric == Numeric::f64;
      const Eigen::Vector3d ax = f64 ? seen(golden[k]) : Eigen::Vector3d(seen(golden[k]).cast<float>().cast<double>());
      const Eigen::Vector3d rx = f64 ? raw : Eigen::Vector3d(raw.cast<float>().cast<double>());
      const Eigen::Vector3d expected = compensated_rate_dps(model, rx, &ax);
      const char* sep = k > 1 ? ",\n    " : "    ";
      if (f64) {
        g_raw += sep + reals(rx.data(), 3);
        g_rate += sep + reals(expected.data(), 3);
      } else {
        const float in[3] = {to_real<float>(rx[0]), to_real<float>(rx[1]), to_real<float>(rx[2])};
        const float out[3] = {real_of<float>(expected[0]), real_of<float>(expected[1]), real_of<float>(expected[2])};
        g_raw += sep + reals(in, 3);
        g_rate += sep + reals(out, 3);
      }
    }
    s += fmt::format("static const {} {}_g_golden_raw_dps[{}][3] = {{\n{}}};\n", real, p, n - 1, g_raw);
    s += fmt::format("static const {} {}_g_golden_rate_dps[{}][3] = {{\n{}}};\n\n", real, p, n - 1, g_rate);
  }
  s += fmt::format("static const {} {}_accel_golden_mps2[{}][3] = {{\n{}}};\n", real, p, n, raw_list);
  s += fmt::format("static const {} {}_accel_golden_force_mps2[{}][3] = {{\n{}}};\n\n", real, p, n, out_list);
  s += c_part("accel-self-test-real", names);
  if (a.has_g_sensitivity) s += c_part("accel-self-test-g", names);
  return s + c_part("accel-self-test-end", names);
}

}  // namespace

std::string accel_part_text(const LinearModel& model, const ExportOptions& o, const std::string& P) {
  const AccelCorrection& a = *model.accel_correction();
  const std::string& p = o.prefix;
  const bool q = o.numeric == Numeric::q31;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  if (q && !(o.accel_lsb_per_g > 0))
    throw_usage("export: this model has an accelerometer part: the q31 form needs --accel-lsb-per-g (its counts)");
  if (q && a.has_g_sensitivity)
    throw_usage(
        "export: the q31 form does not remove the gyro's g-sensitivity; use --numeric f32 or f64 for this model");
  const double tolerance = q ? 1.0 : o.numeric == Numeric::f64 ? 1e-9 : 2e-4;
  // The inputs: zero g, each face at 1 g, and uniform draws within +-16 g (or the counts' range).
  const double range_mps2 = q ? 32767.0 / o.accel_lsb_per_g * kStandardGravity : 16 * kStandardGravity;
  std::vector<Eigen::Vector3d> golden = {a.bias_mps2};
  for (int i = 0; i < 3; ++i)
    for (double sign : {1.0, -1.0})
      golden.emplace_back(a.bias_mps2 + a.K * (sign * kStandardGravity * Eigen::Vector3d::Unit(i)));
  const AccelInputs in{o};
  const auto counts_of = [&](const Eigen::Vector3d& raw, std::int16_t c[3]) { in.counts_of(raw, c); };
  const auto seen = [&](const Eigen::Vector3d& raw) { return in.seen(raw); };
  const rt::q31::q_linear_model qm = q ? q_accel_model(a, o.accel_lsb_per_g) : rt::q31::q_linear_model{};
  const auto error_of = [&](const Eigen::Vector3d& raw) {
    const Eigen::Vector3d x = seen(raw);
    const Eigen::Vector3d lib = a.specific_force_mps2(x);
    if (q) {
      std::int16_t c[3];
      counts_of(raw, c);
      std::int32_t out[3];
      rt::q31::q_linear(&qm, c, out);
      double e = 0;
      for (int i = 0; i < 3; ++i) e = std::max(e, std::abs(out[i] - std::ldexp(lib[i], kQ31RateFractionBits)));
      return e;
    }
    if (o.numeric == Numeric::f64) return (accel_form<double>(a, x) - lib).cwiseAbs().maxCoeff();
    const Eigen::Vector3d xf = x.cast<float>().cast<double>();
    return (accel_form<float>(a, x) - a.specific_force_mps2(xf)).cwiseAbs().maxCoeff();
  };
  Rng rng(o.seed, Stream::export_vectors);
  double worst = 0;
  for (const Eigen::Vector3d& g : golden) worst = std::max(worst, error_of(g));
  constexpr std::size_t kDraws = 5000;
  for (std::size_t k = 0; k < kDraws; ++k) {
    Eigen::Vector3d raw;
    for (int i = 0; i < 3; ++i) raw[i] = (2 * rng.uniform() - 1) * range_mps2;
    worst = std::max(worst, error_of(raw));
  }
  const char* unit = q ? "output LSB" : "m/s^2";
  if (!(worst <= tolerance))
    throw Error(fmt::format(
        "the {} form of the accelerometer part differs from the library by {:.3g} {}, above its tolerance of {:g}",
        to_string(o.numeric), worst, unit, tolerance));

  const CPartNames names{p, o.numeric, "", golden.size()};
  std::string s = "\n/* ---- the accelerometer part (hand-held calibration): f = K_a^-1 (a - b_a) ---- */\n\n";
  s += fmt::format(
      "/* Against gyrocal's double precision over {} inputs within +-{:.4g} m/s^2: at most {:.3g} {} (tolerance "
      "{:g}). */\n",
      golden.size() + kDraws, range_mps2, worst, unit, tolerance);
  if (q) {
    s += fmt::format("#define {}_ACCEL_LSB_PER_G {}\n", P, c_double(o.accel_lsb_per_g));
    s += fmt::format("static const {0}_q_linear_model {0}_accel_model = {{{1}}};\n\n", p, affine_init(qm.map));
    s += c_part("accel-fixed", names);
  } else {
    const bool f64 = o.numeric == Numeric::f64;
    s += fmt::format("#define {}_ACCEL_TOLERANCE_MPS2 {}\n", P,
                     f64 ? c_double(tolerance) : c_float(static_cast<float>(tolerance)));
    s += fmt::format(
        "/* b_a (m/s^2) and K_a^-1 - I, in the kernel's linear structure */\n"
        "static const {0}_linear_model {0}_accel_model = {1};\n\n",
        p, f64 ? accel_init<double>(a) : accel_init<float>(a));
    s += c_part("accel-real", names);
    if (a.has_g_sensitivity) {
      s += fmt::format(
          "/* The gyro's g-sensitivity G, deg/s per m/s^2, row-major */\nstatic const {} {}_g_sensitivity[9] = {};\n\n",
          real, p, f64 ? g_init<double>(a) : g_init<float>(a));
      s += c_part("compensate-with-g", names);
    }
  }
  return s + accel_self_test_text(model, o, golden);
}

}  // namespace gyrocal
