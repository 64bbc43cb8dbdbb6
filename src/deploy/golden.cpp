// The golden vectors of a header and the measurement of a form against the library: the inputs
// every header is checked on, the library's rates for them, and the self-test the header will run,
// run first on this host.
#include <cmath>

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

std::vector<Eigen::Vector3d> golden_inputs(const Model& model, const ExportRange& range) {
  std::vector<Eigen::Vector3d> v;
  const Eigen::Vector3d mid = 0.5 * (range.low_dps + range.high_dps);
  // zero rate: the raw output at rest is near the middle for a calibrated range
  v.push_back(mid);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k <= 8; ++k) {
      Eigen::Vector3d x = mid;
      x[i] = range.low_dps[i] + (range.high_dps[i] - range.low_dps[i]) * k / 8.0;
      v.push_back(x);
    }
  for (int corner = 0; corner < 8; ++corner) {
    Eigen::Vector3d x;
    for (int i = 0; i < 3; ++i)
      x[i] = (corner >> i) & 1 ? 0.9 * range.high_dps[i] + 0.1 * mid[i] : 0.9 * range.low_dps[i] + 0.1 * mid[i];
    v.push_back(x);
  }
  Rng rng(1, Stream::export_vectors);
  for (int k = 0; k < 8; ++k) v.push_back(uniform_in(range, rng));
  if (const ExportType& type = export_type_of(model); type.more_golden_inputs) type.more_golden_inputs(model, v);
  return v;
}

Reference reference(const Model& model, const Eigen::Vector3d& raw) {
  return {model.rate_dps(raw), model.reports_blind() ? model.blind_axes(raw) : 0u};
}

// The input a form actually sees: float-rounded for f32, counts for q31 (as deg/s).
Eigen::Vector3d as_seen(const Eigen::Vector3d& raw, const ExportOptions& o) {
  Eigen::Vector3d x = raw;
  for (int i = 0; i < 3; ++i) {
    if (o.numeric == Numeric::f32) x[i] = to_real<float>(raw[i]);
    if (o.numeric == Numeric::q31) x[i] = to_counts(raw[i], o.lsb_per_dps) / o.lsb_per_dps;
  }
  return x;
}

namespace {

// |form - library| of one input (deg/s, or output LSBs for q31) and that error as a share of its
// tolerance (infinite when the form gives no finite rate); false when the library gives no rate.
bool compare_one(const Model& model,
                 const Compensator& form,
                 const ExportOptions& o,
                 const Eigen::Vector3d& raw,
                 double* error,
                 double* used,
                 bool* flags_differ) {
  const Eigen::Vector3d x = as_seen(raw, o);
  const Reference ref = reference(model, x);
  if (!ref.rate.allFinite()) return false;
  unsigned flags = 0;
  double e = 0, share = 0;
  // A non-finite output counts as an infinite error (std::max would pass a NaN over).
  const auto take = [&](double d, double tolerance) {
    const double a = std::isfinite(d) ? std::abs(d) : INFINITY;
    e = std::max(e, a);
    share = std::max(share, a / tolerance);
  };
  if (o.numeric == Numeric::q31) {
    const std::int16_t c[3] = {to_counts(raw[0], o.lsb_per_dps), to_counts(raw[1], o.lsb_per_dps),
                               to_counts(raw[2], o.lsb_per_dps)};
    std::int32_t q[3];
    flags = form.evaluate_q(c, q);
    for (int i = 0; i < 3; ++i) take(q[i] - std::ldexp(ref.rate[i], kQ31RateFractionBits), 1.0);
  } else {
    const double in[3] = {x[0], x[1], x[2]};
    double out[3];
    flags = form.evaluate(in, out);
    for (int i = 0; i < 3; ++i) take(out[i] - ref.rate[i], tolerance_dps(o.numeric, ref.rate[i]));
  }
  *error = e;
  *used = share;
  *flags_differ = (flags & (rt::kBlindX | rt::kBlindY | rt::kBlindZ)) != ref.flags || (flags & rt::kOutOfRange) != 0;
  return true;
}

}  // namespace

ExportAccuracy measure(const Model& model,
                       const Compensator& form,
                       const ExportOptions& o,
                       const ExportRange& range,
                       const std::vector<Eigen::Vector3d>& golden) {
  ExportAccuracy a;
  Rng rng(o.seed, Stream::export_vectors);
  const std::size_t n = golden.size() + o.test_inputs;
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d raw = k < golden.size() ? golden[k] : uniform_in(range, rng);
    double e = 0, used = 0;
    bool differ = false;
    if (!compare_one(model, form, o, raw, &e, &used, &differ)) {
      ++a.not_evaluable;
      continue;
    }
    ++a.inputs;
    a.flag_differences += differ ? 1 : 0;
    double& worst = o.numeric == Numeric::q31 ? a.max_error_lsb : a.max_error_dps;
    worst = std::max(worst, e);
    if (used > a.tolerance_used) {
      a.tolerance_used = used;
      a.worst_raw_dps = raw;
    }
  }
  if (o.numeric == Numeric::q31) a.max_error_dps = a.max_error_lsb * kQ31RateLsbDps;
  return a;
}

Goldens golden_vectors(const Model& model,
                       const Compensator& form,
                       const ExportOptions& o,
                       const std::vector<Eigen::Vector3d>& golden) {
  Goldens g;
  g.n = golden.size();
  const bool q = o.numeric == Numeric::q31;
  for (std::size_t k = 0; k < golden.size(); ++k) {
    const Eigen::Vector3d x = as_seen(golden[k], o);
    const Reference ref = reference(model, x);
    const char* sep = k ? ",\n    " : "    ";
    bool passes = true;
    unsigned flags = 0;
    if (q) {
      std::int64_t expected[3];
      std::int32_t counts[3];
      std::int16_t c16[3];
      for (int i = 0; i < 3; ++i) {
        counts[i] = c16[i] = to_counts(golden[k][i], o.lsb_per_dps);
        expected[i] = std::llround(std::ldexp(ref.rate[i], kQ31RateFractionBits));
      }
      std::int32_t out[3];
      flags = form.evaluate_q(c16, out);
      for (int i = 0; i < 3; ++i) passes = passes && std::llabs(out[i] - expected[i]) <= 1;
      g.raw_list += sep + i32s(counts, 3);
      g.rate_list += sep + i64s(expected, 3);
    } else if (o.numeric == Numeric::f32) {
      const float in[3] = {to_real<float>(x[0]), to_real<float>(x[1]), to_real<float>(x[2])};
      const float stored[3] = {real_of<float>(ref.rate[0]), real_of<float>(ref.rate[1]), real_of<float>(ref.rate[2])};
      const double in_d[3] = {in[0], in[1], in[2]};
      double out[3];
      flags = form.evaluate(in_d, out);
      // In float, as the header's self-test computes it.
      const auto tolerance = static_cast<float>(kF32ToleranceDps), relative = static_cast<float>(kF32RelativeTolerance);
      for (int i = 0; i < 3; ++i) {
        const float d = static_cast<float>(out[i]) - stored[i];
        const float limit = tolerance + relative * (stored[i] < 0 ? -stored[i] : stored[i]);
        passes = passes && d <= limit && d >= -limit;
      }
      g.raw_list += sep + reals(in, 3);
      g.rate_list += sep + reals(stored, 3);
    } else {
      const double in[3] = {x[0], x[1], x[2]};
      double out[3];
      flags = form.evaluate(in, out);
      for (int i = 0; i < 3; ++i) passes = passes && std::abs(out[i] - ref.rate[i]) <= kF64ToleranceDps;
      g.raw_list += sep + reals(x.data(), 3);
      g.rate_list += sep + reals(ref.rate.data(), 3);
    }
    if (!passes || flags != ref.flags)
      throw Error(fmt::format(
          "the {} header's own self-test would fail on this host at golden vector {} (raw {} deg/s){}: nothing "
          "written{}",
          to_string(o.numeric), k, vec3(golden[k]), flags != ref.flags ? ", its flags" : ", its rate",
          o.numeric == Numeric::f64 ? "" : "; use --numeric f64 or a narrower --range-dps"));
    g.flag_list += (k ? ", " : "") + std::to_string(ref.flags) + "u";
  }
  return g;
}

}  // namespace gyrocal
