#include "gyrocal/deploy/export.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/core/version.hpp"
#include "gyrocal/models/asymmetric.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/models/polynomial.hpp"
#include "gyrocal/models/table.hpp"
#include "gyrocal/runtime/runtime.hpp"

#include "export_internal.hpp"

namespace gyrocal {

namespace rt = runtime;

std::string to_string(Numeric n) { return std::string(kNumerics.name(n)); }
Numeric parse_numeric(const std::string& name) { return kNumerics.parse(name); }

double tolerance_dps(Numeric n, double rate_dps) {
  switch (n) {
    case Numeric::f64:
      return kF64ToleranceDps;
    case Numeric::f32:
      return kF32ToleranceDps + kF32RelativeTolerance * std::abs(rate_dps);
    case Numeric::q31:
      return kQ31RateLsbDps;
  }
  return 0;
}

std::string tolerance_text(Numeric n) {
  switch (n) {
    case Numeric::f64:
      return fmt::format("{:g} deg/s", kF64ToleranceDps);
    case Numeric::f32:
      return fmt::format("{:g} deg/s + {:.2g} |rate|", kF32ToleranceDps, kF32RelativeTolerance);
    case Numeric::q31:
      return "1 output LSB (2^-16 deg/s) for the same counts";
  }
  return "";
}

// Lower case only: the header's macros and include guard are the prefix in upper case, so that two
// prefixes differing in case alone ("gyro", "Gyro") would collide in one program.
void ExportOptions::validate() const {
  auto non_negative = [](double v, const char* flag, const char* unit) {
    if (!(v >= 0 && std::isfinite(v))) throw_usage(fmt::format("{} must be >= 0 {} and finite", flag, unit));
  };
  non_negative(lsb_per_dps, "--lsb-per-dps", "LSB/(deg/s)");
  non_negative(accel_lsb_per_g, "--accel-lsb-per-g", "LSB/g");
  non_negative(range_dps, "--range-dps", "deg/s");
  if (test_inputs < 1 || test_inputs > kMaxTestInputs)
    throw_usage(fmt::format("the accuracy measurement needs 1 to {} test inputs", kMaxTestInputs));
}

void check_c_prefix(const std::string& prefix) {
  const auto lower = [](char c) { return c >= 'a' && c <= 'z'; };
  const bool ok =
      !prefix.empty() && prefix.size() <= 24 && lower(prefix[0]) &&
      std::all_of(prefix.begin(), prefix.end(), [&](char c) { return lower(c) || (c >= '0' && c <= '9') || c == '_'; });
  if (!ok)
    throw_usage(
        fmt::format("--prefix '{}': expected a C identifier of 1 to 24 lower-case letters, digits and '_', starting "
                    "with a letter (its macros are the prefix in upper case)",
                    printable(prefix)));
}

namespace {

// A count as an int16 sensor register gives it: rounded, held to [-32768, 32767]; NaN gives 0.
std::int16_t saturate_int16(double counts) {
  const double c = std::round(counts);
  if (std::isnan(c)) return 0;
  return static_cast<std::int16_t>(std::clamp(c, -32768.0, 32767.0));
}

}  // namespace

std::int16_t to_counts(double raw_dps, double lsb_per_dps) { return saturate_int16(raw_dps * lsb_per_dps); }

namespace {

// ---------------------------------------------------------------- C text of numbers

std::string c_double(double v) {
  if (!std::isfinite(v)) throw Error("a model number is not finite and cannot be exported");
  std::string s = fmt::format("{:.17g}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}
std::string c_float(float v) {
  if (!std::isfinite(v)) throw Error("a model number does not fit in a float and cannot be exported as f32");
  std::string s = fmt::format("{:.9g}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}
std::string c_real(double v) { return c_double(v); }
std::string c_real(float v) { return c_float(v); }
std::string c_i64(std::int64_t v) {
  if (v == std::numeric_limits<std::int64_t>::min()) return "INT64_MIN";
  return fmt::format("INT64_C({})", v);
}
std::string c_i32(std::int32_t v) {
  return v == std::numeric_limits<std::int32_t>::min() ? "INT32_MIN" : std::to_string(v);
}

template <class T, class F>
std::string c_list(const T* v, std::size_t n, F format) {
  std::string s = "{";
  for (std::size_t i = 0; i < n; ++i) s += (i ? ", " : "") + format(v[i]);
  return s + "}";
}
template <class R>
std::string reals(const R* v, std::size_t n) {
  return c_list(v, n, [](R x) { return c_real(x); });
}
std::string i64s(const std::int64_t* v, std::size_t n) { return c_list(v, n, c_i64); }
std::string i32s(const std::int32_t* v, std::size_t n) { return c_list(v, n, c_i32); }
std::string uints(const unsigned* v, std::size_t n) {
  return c_list(v, n, [](unsigned x) { return std::to_string(x) + "u"; });
}

template <class R>
const char* c_type() {
  return std::is_same_v<R, double> ? "double" : "float";
}

// A model number in the form's type; one that the type cannot hold is refused.
template <class R>
R real_of(double v) {
  if (!std::isfinite(v) || std::abs(v) > static_cast<double>(std::numeric_limits<R>::max()))
    throw Error(fmt::format("a model number ({:g}) does not fit in a {}: this form cannot hold the model", v,
                            std::is_same_v<R, double> ? "double" : "float"));
  return static_cast<R>(v);
}

// Row-major copy of a 3x3 matrix.
template <class R>
void put9(R out[9], const Eigen::Matrix3d& m) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = real_of<R>(m(r, c));
}
template <class R>
void put3(R out[3], const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) out[i] = real_of<R>(v[i]);
}

Eigen::Matrix3d inverse(const Eigen::Matrix3d& m) { return m.fullPivLu().inverse(); }

// ---------------------------------------------------------------- the runtime's kernels by type

template <class R>
struct Rt;
template <>
struct Rt<double> {
  using LinearModelData = rt::f64::linear_model;
  using AsymModelData = rt::f64::asym_model;
  using PolyModelData = rt::f64::poly_model;
  using TableModelData = rt::f64::table_model;
  using NnModelData = rt::f64::nn_model;
  static unsigned run(const LinearModelData* m, const double* in, double* out) { return rt::f64::linear(m, in, out); }
  static unsigned run(const AsymModelData* m, const double* in, double* out) { return rt::f64::asym(m, in, out); }
  static unsigned run(const PolyModelData* m, const double* in, double* out) { return rt::f64::poly(m, in, out); }
  static unsigned run(const TableModelData* m, const double* in, double* out) { return rt::f64::table(m, in, out); }
  static unsigned run(const NnModelData* m, const double* in, double* out) { return rt::f64::nn(m, in, out); }
  static constexpr double kTolerance = 1e-12;
};
template <>
struct Rt<float> {
  using LinearModelData = rt::f32::linear_model;
  using AsymModelData = rt::f32::asym_model;
  using PolyModelData = rt::f32::poly_model;
  using TableModelData = rt::f32::table_model;
  using NnModelData = rt::f32::nn_model;
  static unsigned run(const LinearModelData* m, const float* in, float* out) { return rt::f32::linear(m, in, out); }
  static unsigned run(const AsymModelData* m, const float* in, float* out) { return rt::f32::asym(m, in, out); }
  static unsigned run(const PolyModelData* m, const float* in, float* out) { return rt::f32::poly(m, in, out); }
  static unsigned run(const TableModelData* m, const float* in, float* out) { return rt::f32::table(m, in, out); }
  static unsigned run(const NnModelData* m, const float* in, float* out) { return rt::f32::nn(m, in, out); }
  static constexpr float kTolerance = 4e-6F;
};

// An input in the form's type: beyond its range, its largest value (a float cast of a double it
// cannot hold would be undefined).
template <class R>
R to_real(double v) {
  const double limit = static_cast<double>(std::numeric_limits<R>::max());
  return static_cast<R>(std::isnan(v) ? v : std::clamp(v, -limit, limit));
}

// A floating-point form: M is the runtime's model structure.
template <class R, class M>
class RealCompensator : public Compensator {
 public:
  unsigned evaluate(const double raw_dps[3], double rate_dps[3]) const override {
    const R in[3] = {to_real<R>(raw_dps[0]), to_real<R>(raw_dps[1]), to_real<R>(raw_dps[2])};
    R out[3];
    const unsigned flags = Rt<R>::run(&model_data, in, out);
    for (int i = 0; i < 3; ++i) rate_dps[i] = out[i];
    return flags;
  }
  unsigned evaluate_q(const std::int16_t*, std::int32_t*) const override {
    throw Error("internal: a floating-point form has no fixed-point evaluation");
  }

 protected:
  M model_data{};  // the runtime structure of the model
};

std::string model_init(const std::string& prefix, const std::string& type, const std::string& init) {
  return fmt::format("static const {0}_{1} {0}_model = {2};\n", prefix, type, init);
}

template <class R>
class LinearForm final : public RealCompensator<R, typename Rt<R>::LinearModelData> {
 public:
  explicit LinearForm(const LinearModel& model) {
    put3(this->model_data.bias_dps, model.bias_dps());
    put9(this->model_data.k_inv_minus_identity, model.K_inv() - Eigen::Matrix3d::Identity());
  }
  std::string c_definitions(const std::string& p) const override {
    return model_init(
        p, "linear_model",
        "{" + reals(this->model_data.bias_dps, 3) + ", " + reals(this->model_data.k_inv_minus_identity, 9) + "}");
  }
  std::string kernel() const override { return "linear"; }
  std::string section() const override { return "linear"; }
  std::size_t data_bytes() const override { return sizeof(this->model_data); }
};

template <class R>
class AsymForm final : public RealCompensator<R, typename Rt<R>::AsymModelData> {
 public:
  explicit AsymForm(const AsymmetricLinearModel& model) {
    put3(this->model_data.bias_dps, model.bias_dps());
    put9(this->model_data.mean_inv, inverse(model.K()) - Eigen::Matrix3d::Identity());
    for (unsigned s = 0; s < 8; ++s) {
      Eigen::Matrix3d M = model.K();
      for (int i = 0; i < 3; ++i) M(i, i) = (s >> i) & 1u ? model.scale_pos()[i] : model.scale_neg()[i];
      put9(this->model_data.octant_inv[s], inverse(M) - Eigen::Matrix3d::Identity());
    }
  }
  std::string c_definitions(const std::string& p) const override {
    std::string octants = "{";
    for (unsigned s = 0; s < 8; ++s) octants += (s ? ", " : "") + reals(this->model_data.octant_inv[s], 9);
    return model_init(
        p, "asym_model",
        "{" + reals(this->model_data.bias_dps, 3) + ", " + reals(this->model_data.mean_inv, 9) + ", " + octants + "}}");
  }
  std::string kernel() const override { return "asym"; }
  std::string section() const override { return "linear-asym"; }
  std::size_t data_bytes() const override { return sizeof(this->model_data); }
};

template <class R>
class PolyForm final : public RealCompensator<R, typename Rt<R>::PolyModelData> {
 public:
  explicit PolyForm(const PolynomialModel& model) {
    put3(this->model_data.bias_dps, model.bias_dps());
    put9(this->model_data.k, model.K());
    put9(this->model_data.k_inv, model.K_inv());
    this->model_data.rate_scale_dps = real_of<R>(model.rate_scale_dps());
    this->model_data.tolerance = Rt<R>::kTolerance;
    const Eigen::MatrixXd& c = model.coefficients_dps();
    this->model_data.terms = static_cast<unsigned>(c.cols());
    for (int i = 0; i < 3; ++i)
      for (Eigen::Index t = 0; t < c.cols(); ++t) coefficients_.push_back(real_of<R>(c(i, t)));
    this->model_data.coefficients_dps = coefficients_.data();
  }
  std::string c_definitions(const std::string& p) const override {
    const auto& m = this->model_data;
    std::string s = fmt::format("static const {} {}_coefficients_dps[{}] = {};\n", c_type<R>(), p, coefficients_.size(),
                                reals(coefficients_.data(), coefficients_.size()));
    return s + model_init(
                   p, "poly_model",
                   fmt::format("{{{}, {}, {}, {}, {}, {}u, {}_coefficients_dps}}", reals(m.bias_dps, 3), reals(m.k, 9),
                               reals(m.k_inv, 9), c_real(m.rate_scale_dps), c_real(m.tolerance), m.terms, p));
  }
  std::string kernel() const override { return "poly"; }
  std::string section() const override { return "poly"; }
  std::size_t data_bytes() const override { return sizeof(this->model_data) + coefficients_.size() * sizeof(R); }

 private:
  std::vector<R> coefficients_;
};

// The outputs of axis a's blind band: from the first zero-rate knot to the last of its run.
bool blind_band(const AxisTable& a, double* low, double* high) {
  if (a.blind_band_dps <= 0) return false;
  const auto first = std::find(a.rate_dps.begin(), a.rate_dps.end(), 0.0);
  if (first == a.rate_dps.end()) return false;
  const auto last = std::find_if(first, a.rate_dps.end(), [](double r) { return r != 0.0; }) - 1;
  *low = a.output_dps[static_cast<std::size_t>(first - a.rate_dps.begin())];
  *high = a.output_dps[static_cast<std::size_t>(last - a.rate_dps.begin())];
  return true;
}

template <class R>
class TableForm final : public RealCompensator<R, typename Rt<R>::TableModelData> {
 public:
  explicit TableForm(const TableModel& model) {
    auto& m = this->model_data;
    put3(m.bias_dps, model.bias_dps());
    put9(m.k, model.K());
    put9(m.k_inv, model.K_inv());
    for (int i = 0; i < 3; ++i) {
      const AxisTable& a = model.axis(i);
      for (double v : a.output_dps) output_[i].push_back(real_of<R>(v));
      for (double v : a.rate_dps) rate_[i].push_back(real_of<R>(v));
      for (std::size_t k = 1; k < output_[i].size(); ++k)
        if (!(output_[i][k] > output_[i][k - 1]))
          throw Error(fmt::format("the table's knots of axis {} are too close to be told apart in {}", i, c_type<R>()));
      m.output_dps[i] = output_[i].data();
      m.rate_dps[i] = rate_[i].data();
      m.knots[i] = static_cast<unsigned>(output_[i].size());
      double lo = 0, hi = 0;
      m.has_blind[i] = blind_band(a, &lo, &hi) ? 1u : 0u;
      m.blind_low_output_dps[i] = real_of<R>(lo);
      m.blind_high_output_dps[i] = real_of<R>(hi);
    }
  }
  std::string c_definitions(const std::string& p) const override {
    const auto& m = this->model_data;
    std::string s;
    const char* axes[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      s += fmt::format("static const {} {}_output_dps_{}[{}] = {};\n", c_type<R>(), p, axes[i], output_[i].size(),
                       reals(output_[i].data(), output_[i].size()));
      s += fmt::format("static const {} {}_rate_dps_{}[{}] = {};\n", c_type<R>(), p, axes[i], rate_[i].size(),
                       reals(rate_[i].data(), rate_[i].size()));
    }
    return s + model_init(p, "table_model",
                          fmt::format("{{{0}, {1}, {{{2}_output_dps_x, {2}_output_dps_y, {2}_output_dps_z}}, "
                                      "{{{2}_rate_dps_x, {2}_rate_dps_y, {2}_rate_dps_z}}, {3}, {4}, {5}, {6}}}",
                                      reals(m.bias_dps, 3), reals(m.k, 9) + ", " + reals(m.k_inv, 9), p,
                                      uints(m.knots, 3), uints(m.has_blind, 3), reals(m.blind_low_output_dps, 3),
                                      reals(m.blind_high_output_dps, 3)));
  }
  std::string kernel() const override { return "table"; }
  std::string section() const override { return "table"; }
  std::size_t data_bytes() const override {
    std::size_t n = sizeof(this->model_data);
    for (int i = 0; i < 3; ++i) n += (output_[i].size() + rate_[i].size()) * sizeof(R);
    return n;
  }

 private:
  std::vector<R> output_[3], rate_[3];
};

void check_network(const Network& net) {
  for (int s : net.sizes())
    if (s > rt::f64::nn_max_units)
      throw Error(fmt::format("the network has a layer of {} units; exported networks hold up to {} per layer", s,
                              static_cast<int>(rt::f64::nn_max_units)));
}

template <class R>
class NnForm final : public RealCompensator<R, typename Rt<R>::NnModelData> {
 public:
  explicit NnForm(const NnModel& model) {
    const Network& net = model.network();
    check_network(net);
    auto& m = this->model_data;
    for (int s : net.sizes()) sizes_.push_back(static_cast<std::uint16_t>(s));
    // The runtime's order is the network's own: per layer W row-major, then the biases.
    for (Eigen::Index k = 0; k < net.parameters().size(); ++k) parameters_.push_back(real_of<R>(net.parameters()[k]));
    m.layers = static_cast<unsigned>(sizes_.size() - 1);
    m.sizes = sizes_.data();
    m.parameters = parameters_.data();
    const MinMaxScaling& in = model.input_scaling();
    const MinMaxScaling& out = model.target_scaling();
    for (int i = 0; i < 3; ++i) {
      m.input_min_dps[i] = real_of<R>(in.min[i]);
      m.input_range_dps[i] = real_of<R>(in.max[i] - in.min[i]);
      m.target_min_dps[i] = real_of<R>(out.min[i]);
      m.target_half_dps[i] = real_of<R>(0.5 * (out.max[i] - out.min[i]));
    }
  }
  std::string c_definitions(const std::string& p) const override {
    const auto& m = this->model_data;
    std::string s =
        fmt::format("static const uint16_t {}_sizes[{}] = {};\n", p, sizes_.size(),
                    c_list(sizes_.data(), sizes_.size(), [](std::uint16_t v) { return std::to_string(v); }));
    s += fmt::format("static const {} {}_parameters[{}] = {};\n", c_type<R>(), p, parameters_.size(),
                     reals(parameters_.data(), parameters_.size()));
    return s + model_init(p, "nn_model",
                          fmt::format("{{{}u, {}_sizes, {}_parameters, {}, {}, {}, {}}}", m.layers, p, p,
                                      reals(m.input_min_dps, 3), reals(m.input_range_dps, 3),
                                      reals(m.target_min_dps, 3), reals(m.target_half_dps, 3)));
  }
  std::string kernel() const override { return "nn"; }
  std::string section() const override { return "nn"; }
  std::size_t data_bytes() const override {
    return sizeof(this->model_data) + sizes_.size() * sizeof(std::uint16_t) + parameters_.size() * sizeof(R);
  }

 private:
  std::vector<std::uint16_t> sizes_;
  std::vector<R> parameters_;
};

// ---------------------------------------------------------------- fixed point

std::int64_t round_to_i64(double v, const std::string& what) {
  if (!(std::abs(v) < 9.2e18)) throw Error(fmt::format("{} does not fit in 64 bits of fixed point", what));
  return static_cast<std::int64_t>(std::llround(v));
}
std::int32_t round_to_i32(double v, const std::string& what) {
  if (!(std::abs(v) < 2147483647.0)) throw Error(fmt::format("{} does not fit in 32 bits of fixed point", what));
  return static_cast<std::int32_t>(std::lround(v));
}

// out = round((A c - offset) / 2^shift) in units of 2^-frac: A in (units of out) per count, with the
// largest shift that keeps every coefficient below 2^30.
rt::q31::q_affine make_affine(const Eigen::Matrix3d& per_count, const Eigen::Vector3d& offset, int frac) {
  rt::q31::q_affine m{};
  const double largest = std::max(per_count.cwiseAbs().maxCoeff(), 1e-300);
  int shift = static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / (largest * std::ldexp(1.0, frac)))));
  shift = std::clamp(shift, 1, 40);
  while (shift > 1 && std::abs(offset.cwiseAbs().maxCoeff()) * std::ldexp(1.0, frac + shift) > 4e18) --shift;
  m.shift = static_cast<unsigned>(shift);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c)
      m.a[3 * r + c] = round_to_i32(std::ldexp(per_count(r, c), frac + shift), "a scale-factor coefficient");
    m.offset[r] = round_to_i64(std::ldexp(offset[r], frac + shift), "a bias");
  }
  return m;
}

std::string affine_init(const rt::q31::q_affine& m) {
  return fmt::format("{{{}, {}, {}u}}", i32s(m.a, 9), i64s(m.offset, 3), m.shift);
}

template <class M>
class FixedCompensator : public Compensator {
 public:
  unsigned evaluate(const double*, double*) const override {
    throw Error("internal: the q31 form evaluates counts (evaluate_q)");
  }

 protected:
  M model_data{};  // the runtime structure of the model
};

class QLinearForm final : public FixedCompensator<rt::q31::q_linear_model> {
 public:
  QLinearForm(const LinearModel& model, double lsb) {
    model_data.map = make_affine(model.K_inv() / lsb, model.K_inv() * model.bias_dps(), kQ31RateFractionBits);
  }
  unsigned evaluate_q(const std::int16_t* c, std::int32_t* out) const override {
    return rt::q31::q_linear(&model_data, c, out);
  }
  std::string c_definitions(const std::string& p) const override {
    return model_init(p, "q_linear_model", "{" + affine_init(model_data.map) + "}");
  }
  std::string kernel() const override { return "q_linear"; }
  std::string section() const override { return "fixed-linear"; }
  std::size_t data_bytes() const override { return sizeof(model_data); }
};

class QAsymForm final : public FixedCompensator<rt::q31::q_asym_model> {
 public:
  QAsymForm(const AsymmetricLinearModel& model, double lsb) {
    const Eigen::Vector3d& b = model.bias_dps();
    const Eigen::Matrix3d mean = inverse(model.K());
    model_data.mean = make_affine(mean / lsb, mean * b, kQ31RateFractionBits);
    for (unsigned s = 0; s < 8; ++s) {
      Eigen::Matrix3d M = model.K();
      for (int i = 0; i < 3; ++i) M(i, i) = (s >> i) & 1u ? model.scale_pos()[i] : model.scale_neg()[i];
      const Eigen::Matrix3d inv = inverse(M);
      model_data.octant[s] = make_affine(inv / lsb, inv * b, kQ31RateFractionBits);
    }
  }
  unsigned evaluate_q(const std::int16_t* c, std::int32_t* out) const override {
    return rt::q31::q_asym(&model_data, c, out);
  }
  std::string c_definitions(const std::string& p) const override {
    std::string octants = "{";
    for (unsigned s = 0; s < 8; ++s) octants += (s ? ", " : "") + affine_init(model_data.octant[s]);
    return model_init(p, "q_asym_model", "{" + affine_init(model_data.mean) + ", " + octants + "}}");
  }
  std::string kernel() const override { return "q_asym"; }
  std::string section() const override { return "fixed-linear-asym"; }
  std::size_t data_bytes() const override { return sizeof(model_data); }
};

constexpr int kInternalFractionBits = 24;  // fixed-point rates inside poly and table: 2^-24 deg/s
// What the q31 table holds, so that its 64-bit interpolation cannot overflow: knots within the
// int32 output's range, and segments no steeper than this (a gyro's are near 1).
constexpr double kQ31LargestRateDps = 32768;
constexpr double kQ31LargestSlope = 1000;

class QPolyForm final : public FixedCompensator<rt::q31::q_poly_model> {
 public:
  QPolyForm(const PolynomialModel& model, double lsb) {
    const Eigen::Matrix3d& Ki = model.K_inv();
    if (Ki.cwiseAbs().maxCoeff() >= 2.0)
      throw Error("the q31 form of poly needs |K^-1| < 2 in every entry (a gyro's K is near the identity)");
    model_data.linear = make_affine(Ki / lsb, Ki * model.bias_dps(), kInternalFractionBits);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) model_data.k_inv[3 * r + c] = round_to_i32(std::ldexp(Ki(r, c), 28), "K^-1");
    const double W = model.rate_scale_dps();
    model_data.inv_scale = round_to_i32(std::ldexp(1.0, 30) / W, "1 / rate_scale_dps (a rate scale below 0.5 deg/s)");
    model_data.w_limit = round_to_i64(std::ldexp(1.4 * W, kInternalFractionBits), "1.4 rate_scale_dps");
    const Eigen::MatrixXd& c = model.coefficients_dps();
    model_data.terms = static_cast<unsigned>(c.cols());
    for (int i = 0; i < 3; ++i) {
      // Horner's partial sums stay below sum_t |c_t| 1.96^t deg/s for |u| <= 1.4.
      double bound = 0;
      for (Eigen::Index t = 0; t < c.cols(); ++t) {
        bound += std::abs(c(i, t)) * std::pow(1.96, static_cast<double>(t));
        coefficients_.push_back(round_to_i64(std::ldexp(c(i, t), kInternalFractionBits), "an odd-term coefficient"));
      }
      if (bound >= 60.0)
        throw Error(
            fmt::format("the q31 form of poly holds odd terms up to 60 deg/s at 1.4 times the rate scale; "
                        "axis {}'s reach {:.3g} deg/s: use f32",
                        i, bound));
    }
    model_data.coefficients = coefficients_.data();
  }
  unsigned evaluate_q(const std::int16_t* c, std::int32_t* out) const override {
    return rt::q31::q_poly(&model_data, c, out);
  }
  std::string c_definitions(const std::string& p) const override {
    std::string s = fmt::format("static const int64_t {}_coefficients[{}] = {};\n", p, coefficients_.size(),
                                i64s(coefficients_.data(), coefficients_.size()));
    return s + model_init(p, "q_poly_model",
                          fmt::format("{{{}, {}, {}, {}, {}u, {}_coefficients}}", affine_init(model_data.linear),
                                      i32s(model_data.k_inv, 9), model_data.inv_scale, c_i64(model_data.w_limit),
                                      model_data.terms, p));
  }
  std::string kernel() const override { return "q_poly"; }
  std::string section() const override { return "fixed-poly"; }
  std::size_t data_bytes() const override { return sizeof(model_data) + coefficients_.size() * sizeof(std::int64_t); }

 private:
  std::vector<std::int64_t> coefficients_;
};

class QTableForm final : public FixedCompensator<rt::q31::q_table_model> {
 public:
  QTableForm(const TableModel& model, double lsb) {
    model_data.raw = make_affine(Eigen::Matrix3d::Identity() / lsb, Eigen::Vector3d::Zero(), kInternalFractionBits);
    model_data.linear = make_affine(model.K_inv() / lsb, model.K_inv() * model.bias_dps(), kInternalFractionBits);
    const Eigen::Matrix3d& K = model.K();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        if (r != c && std::abs(K(r, c)) >= 1.0)
          throw Error("the q31 form of table holds cross-axis terms below 1 (|K_ij| < 1 off the diagonal)");
        model_data.cross[3 * r + c] = r == c ? 0 : round_to_i32(std::ldexp(K(r, c), 30), "a cross-axis term");
      }
    for (int i = 0; i < 3; ++i) {
      const AxisTable& a = model.axis(i);
      for (double v : a.output_dps) output_[i].push_back(round_to_i64(std::ldexp(v, kInternalFractionBits), "a knot"));
      for (double v : a.rate_dps) rate_[i].push_back(round_to_i64(std::ldexp(v, kInternalFractionBits), "a knot"));
      for (std::size_t k = 0; k < a.output_dps.size(); ++k)
        if (!(std::abs(a.output_dps[k]) <= kQ31LargestRateDps && std::abs(a.rate_dps[k]) <= kQ31LargestRateDps))
          throw Error(fmt::format("the q31 form of table holds knots within +-{:g} deg/s", kQ31LargestRateDps));
      for (std::size_t k = 1; k < output_[i].size(); ++k) {
        if (!(output_[i][k] > output_[i][k - 1]))
          throw Error(fmt::format("the table's knots of axis {} are closer than 2^-24 deg/s", i));
        const double slope = (a.rate_dps[k] - a.rate_dps[k - 1]) / (a.output_dps[k] - a.output_dps[k - 1]);
        if (!(slope <= kQ31LargestSlope))
          throw Error(
              fmt::format("the q31 form of table holds segments of slope up to {:g} (deg/s of rate per deg/s of "
                          "output); axis {} has {:.3g}",
                          kQ31LargestSlope, i, slope));
      }
      model_data.output[i] = output_[i].data();
      model_data.rate[i] = rate_[i].data();
      model_data.knots[i] = static_cast<unsigned>(output_[i].size());
      double lo = 0, hi = 0;
      model_data.has_blind[i] = blind_band(a, &lo, &hi) ? 1u : 0u;
      model_data.blind_low_output[i] = round_to_i64(std::ldexp(lo, kInternalFractionBits), "a blind band");
      model_data.blind_high_output[i] = round_to_i64(std::ldexp(hi, kInternalFractionBits), "a blind band");
    }
  }
  unsigned evaluate_q(const std::int16_t* c, std::int32_t* out) const override {
    return rt::q31::q_table(&model_data, c, out);
  }
  std::string c_definitions(const std::string& p) const override {
    std::string s;
    const char* axes[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      s += fmt::format("static const int64_t {}_output_{}[{}] = {};\n", p, axes[i], output_[i].size(),
                       i64s(output_[i].data(), output_[i].size()));
      s += fmt::format("static const int64_t {}_rate_{}[{}] = {};\n", p, axes[i], rate_[i].size(),
                       i64s(rate_[i].data(), rate_[i].size()));
    }
    return s + model_init(
                   p, "q_table_model",
                   fmt::format("{{{0}, {1}, {2}, {{{3}_output_x, {3}_output_y, {3}_output_z}}, "
                               "{{{3}_rate_x, {3}_rate_y, {3}_rate_z}}, {4}, {5}, {6}, {7}}}",
                               affine_init(model_data.raw), affine_init(model_data.linear), i32s(model_data.cross, 9),
                               p, uints(model_data.knots, 3), uints(model_data.has_blind, 3),
                               i64s(model_data.blind_low_output, 3), i64s(model_data.blind_high_output, 3)));
  }
  std::string kernel() const override { return "q_table"; }
  std::string section() const override { return "fixed-table"; }
  std::size_t data_bytes() const override {
    std::size_t n = sizeof(model_data);
    for (int i = 0; i < 3; ++i) n += (output_[i].size() + rate_[i].size()) * sizeof(std::int64_t);
    return n;
  }

 private:
  std::vector<std::int64_t> output_[3], rate_[3];
};

class QNnForm final : public FixedCompensator<rt::q31::q_nn_model> {
 public:
  QNnForm(const NnModel& model, double lsb) {
    const Network& net = model.network();
    check_network(net);
    for (int s : net.sizes()) sizes_.push_back(static_cast<std::uint16_t>(s));
    const Eigen::VectorXd& theta = net.parameters();
    for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
      const std::size_t n_in = sizes_[l], n_out = sizes_[l + 1];
      const std::size_t first = net.offsets()[l];
      double largest = 1e-300;
      for (std::size_t k = 0; k < n_in * n_out; ++k)
        largest = std::max(largest, std::abs(theta[static_cast<Eigen::Index>(first + k)]));
      const int shift = std::clamp(static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / largest))), 0, 40);
      if (shift < 8) throw Error("the q31 form of nn holds weights below 2^22");
      shift_.push_back(static_cast<std::uint8_t>(shift));
      for (std::size_t k = 0; k < n_in * n_out; ++k)
        weights_.push_back(round_to_i32(std::ldexp(theta[static_cast<Eigen::Index>(first + k)], shift), "a weight"));
      for (std::size_t k = 0; k < n_out; ++k) {
        const double b = theta[static_cast<Eigen::Index>(first + n_in * n_out + k)];
        if (!(std::abs(b) < 1e6)) throw Error("the q31 form of nn holds biases below 1e6");
        biases_.push_back(round_to_i64(std::ldexp(b, 32), "a bias"));
      }
    }
    model_data.layers = static_cast<unsigned>(sizes_.size() - 1);
    model_data.sizes = sizes_.data();
    model_data.weights = weights_.data();
    model_data.biases = biases_.data();
    model_data.shift = shift_.data();
    // u = counts 2 / (range lsb) - (2 min / range + 1), in Q31.
    const MinMaxScaling& in = model.input_scaling();
    double largest_gain = 1e-300;
    for (int i = 0; i < 3; ++i) {
      const double range = in.max[i] - in.min[i];
      if (range > 0) largest_gain = std::max(largest_gain, 2.0 / (range * lsb));
    }
    const int input_shift = std::clamp(
        static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / (largest_gain * std::ldexp(1.0, 31))))), 1, 40);
    model_data.input_shift = static_cast<unsigned>(input_shift);
    for (int i = 0; i < 3; ++i) {
      const double range = in.max[i] - in.min[i];
      model_data.input_gain[i] =
          range > 0 ? round_to_i32(std::ldexp(2.0 / (range * lsb), 31 + input_shift), "an input gain") : 0;
      model_data.input_offset[i] =
          range > 0 ? round_to_i64(std::ldexp(2.0 * in.min[i] / range + 1.0, 31), "an input offset") : 0;
    }
    // rate_Q16 = round((min 2^(16+ts) + (y+1)_Q28 half 2^(ts-12)) / 2^ts)
    const MinMaxScaling& out = model.target_scaling();
    double largest_half = 1e-300, largest_min = 1e-300;
    for (int i = 0; i < 3; ++i) {
      largest_half = std::max(largest_half, 0.5 * std::abs(out.max[i] - out.min[i]));
      largest_min = std::max(largest_min, std::abs(out.min[i]));
    }
    int ts = static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / largest_half))) + 12;
    ts = std::min(ts, static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 60) / largest_min))) - 16);
    if (ts < 13) throw Error("the q31 form of nn holds target ranges below 2^30 deg/s");
    ts = std::min(ts, 50);
    model_data.target_shift = static_cast<unsigned>(ts);
    for (int i = 0; i < 3; ++i) {
      model_data.target_min[i] = round_to_i64(std::ldexp(out.min[i], 16 + ts), "a target minimum");
      model_data.target_half[i] = round_to_i32(std::ldexp(0.5 * (out.max[i] - out.min[i]), ts - 12), "a target range");
    }
  }
  unsigned evaluate_q(const std::int16_t* c, std::int32_t* out) const override {
    return rt::q31::q_nn(&model_data, c, out);
  }
  std::string c_definitions(const std::string& p) const override {
    std::string s =
        fmt::format("static const uint16_t {}_sizes[{}] = {};\n", p, sizes_.size(),
                    c_list(sizes_.data(), sizes_.size(), [](std::uint16_t v) { return std::to_string(v); }));
    s += fmt::format("static const int32_t {}_weights[{}] = {};\n", p, weights_.size(),
                     i32s(weights_.data(), weights_.size()));
    s += fmt::format("static const int64_t {}_biases[{}] = {};\n", p, biases_.size(),
                     i64s(biases_.data(), biases_.size()));
    s += fmt::format("static const uint8_t {}_shift[{}] = {};\n", p, shift_.size(),
                     c_list(shift_.data(), shift_.size(), [](std::uint8_t v) { return std::to_string(v); }));
    return s + model_init(
                   p, "q_nn_model",
                   fmt::format("{{{0}u, {1}_sizes, {1}_weights, {1}_biases, {1}_shift, {2}, {3}, {4}u, {5}, {6}, "
                               "{7}u}}",
                               model_data.layers, p, i32s(model_data.input_gain, 3), i64s(model_data.input_offset, 3),
                               model_data.input_shift, i64s(model_data.target_min, 3), i32s(model_data.target_half, 3),
                               model_data.target_shift));
  }
  std::string kernel() const override { return "q_nn"; }
  std::string section() const override { return "fixed-nn"; }
  std::size_t data_bytes() const override {
    return sizeof(model_data) + sizes_.size() * 2 + weights_.size() * 4 + biases_.size() * 8 + shift_.size();
  }

 private:
  std::vector<std::uint16_t> sizes_;
  std::vector<std::int32_t> weights_;
  std::vector<std::int64_t> biases_;
  std::vector<std::uint8_t> shift_;
};

template <class R>
std::unique_ptr<Compensator> make_real(const Model& model) {
  if (const auto* m = dynamic_cast<const LinearModel*>(&model)) return std::make_unique<LinearForm<R>>(*m);
  if (const auto* m = dynamic_cast<const AsymmetricLinearModel*>(&model)) return std::make_unique<AsymForm<R>>(*m);
  if (const auto* m = dynamic_cast<const PolynomialModel*>(&model)) return std::make_unique<PolyForm<R>>(*m);
  if (const auto* m = dynamic_cast<const TableModel*>(&model)) return std::make_unique<TableForm<R>>(*m);
  if (const auto* m = dynamic_cast<const NnModel*>(&model)) return std::make_unique<NnForm<R>>(*m);
  throw Error("the " + model.type() + " model has no C form");
}

std::unique_ptr<Compensator> make_fixed(const Model& model, double lsb) {
  if (const auto* m = dynamic_cast<const LinearModel*>(&model)) return std::make_unique<QLinearForm>(*m, lsb);
  if (const auto* m = dynamic_cast<const AsymmetricLinearModel*>(&model)) return std::make_unique<QAsymForm>(*m, lsb);
  if (const auto* m = dynamic_cast<const PolynomialModel*>(&model)) return std::make_unique<QPolyForm>(*m, lsb);
  if (const auto* m = dynamic_cast<const TableModel*>(&model)) return std::make_unique<QTableForm>(*m, lsb);
  if (const auto* m = dynamic_cast<const NnModel*>(&model)) return std::make_unique<QNnForm>(*m, lsb);
  throw Error("the " + model.type() + " model has no C form");
}

}  // namespace

std::unique_ptr<Compensator> make_compensator(const Model& model, const ExportOptions& options) {
  switch (options.numeric) {
    case Numeric::f64:
      return make_real<double>(model);
    case Numeric::f32:
      return make_real<float>(model);
    case Numeric::q31:
      if (!(options.lsb_per_dps > 0)) throw_usage("--numeric q31 takes int16 counts: give --lsb-per-dps");
      return make_fixed(model, options.lsb_per_dps);
  }
  throw Error("internal: unknown numeric form");
}

// ---------------------------------------------------------------- range and vectors

namespace {

// The largest raw output magnitude a linear model is exported for when neither --range-dps nor a
// sensitivity says: the widest full scale of common MEMS gyros.
constexpr double kDefaultLinearRangeDps = 2000;

}  // namespace

Eigen::Vector3d uniform_in(const ExportRange& range, Rng& rng) {
  Eigen::Vector3d x;
  for (int i = 0; i < 3; ++i) x[i] = range.low_dps[i] + (range.high_dps[i] - range.low_dps[i]) * rng.uniform();
  return x;
}

ExportRange export_range(const Model& model, const ExportOptions& options) {
  ExportRange r;
  if (options.range_dps > 0) {
    r.low_dps = Eigen::Vector3d::Constant(-options.range_dps);
    r.high_dps = Eigen::Vector3d::Constant(options.range_dps);
    r.source = fmt::format("+-{:g} deg/s on every axis (--range-dps)", options.range_dps);
  } else if (const auto* t = dynamic_cast<const TableModel*>(&model)) {
    for (int i = 0; i < 3; ++i) {
      r.low_dps[i] = t->axis(i).output_dps.front();
      r.high_dps[i] = t->axis(i).output_dps.back();
    }
    r.source = "the outputs of the table's first and last knots";
  } else if (const auto* n = dynamic_cast<const NnModel*>(&model)) {
    r.low_dps = n->input_scaling().min;
    r.high_dps = n->input_scaling().max;
    r.source = "the raw outputs the network was trained on (its input scaling)";
  } else if (const auto* p = dynamic_cast<const PolynomialModel*>(&model)) {
    const double W = p->rate_scale_dps();
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      w[i] = W;
      const double hi = p->output_dps(w)[i];
      w[i] = -W;
      const double lo = p->output_dps(w)[i];
      r.low_dps[i] = std::min(lo, hi);
      r.high_dps[i] = std::max(lo, hi);
    }
    r.source = fmt::format("the outputs at +-{:g} deg/s, the polynomial's rate scale (its calibrated range)", W);
  } else if (options.lsb_per_dps > 0) {
    const double full = 32767.0 / options.lsb_per_dps;
    r.low_dps = Eigen::Vector3d::Constant(-full);
    r.high_dps = Eigen::Vector3d::Constant(full);
    r.source = fmt::format("+-{:.6g} deg/s, the int16 full scale at {:g} LSB/(deg/s)", full, options.lsb_per_dps);
  } else {
    r.low_dps = Eigen::Vector3d::Constant(-kDefaultLinearRangeDps);
    r.high_dps = Eigen::Vector3d::Constant(kDefaultLinearRangeDps);
    r.source = fmt::format("+-{:g} deg/s: a linear model holds at any rate (set --range-dps)", kDefaultLinearRangeDps);
  }
  if (options.lsb_per_dps > 0) {
    const double full = 32767.0 / options.lsb_per_dps;
    for (int i = 0; i < 3; ++i) {
      r.low_dps[i] = std::max(r.low_dps[i], -full);
      r.high_dps[i] = std::min(r.high_dps[i], full);
    }
  }
  return r;
}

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
  if (const auto* t = dynamic_cast<const TableModel*>(&model))
    for (int i = 0; i < 3; ++i) {
      double lo = 0, hi = 0;
      if (!blind_band(t->axis(i), &lo, &hi)) continue;
      Eigen::Vector3d x = t->bias_dps();
      x[i] = 0.5 * (lo + hi);
      v.push_back(x);
    }
  return v;
}

namespace {

// The library's rate and flags for one raw input.
struct Reference {
  Eigen::Vector3d rate;
  unsigned flags;
};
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
  *flags_differ = (flags & 7u) != ref.flags || (flags & rt::kOutOfRange) != 0;
  return true;
}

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

}  // namespace

// ---------------------------------------------------------------- kernel text

namespace internal {
extern const char* const kKernelSource;  // kernels.inc, compiled in (generated/kernels_text.cpp)
}

const std::string& kernel_source() {
  static const std::string text = internal::kKernelSource;
  return text;
}

namespace {

// The text of one section, from its marker line to the next one.
std::string section_text(const std::string& name) {
  const std::string& src = kernel_source();
  const std::string marker = "/* gyrocal-kernel: " + name + " */";
  const std::size_t at = src.find(marker + "\n");
  if (at == std::string::npos) throw Error("internal: kernels.inc has no section " + name);
  const std::size_t end = src.find("/* gyrocal-kernel: ", at + marker.size());
  return src.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

// Replaces NAME(arg) by replace(arg) throughout text.
template <class F>
std::string replace_calls(const std::string& text, const std::string& name, F replace) {
  std::string out;
  std::size_t pos = 0;
  const std::string open = name + "(";
  while (true) {
    const std::size_t at = text.find(open, pos);
    if (at == std::string::npos) break;
    const std::size_t close = text.find(')', at);
    if (close == std::string::npos) throw Error("internal: an unclosed " + name + " in kernels.inc");
    out.append(text, pos, at - pos);
    out += replace(text.substr(at + open.size(), close - at - open.size()));
    pos = close + 1;
  }
  return out + text.substr(pos);
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

}  // namespace

std::string kernel_text(const std::string& prefix, Numeric numeric, const std::string& section) {
  std::string text = section_text("common");
  if (numeric == Numeric::q31) {
    text += section_text("fixed") + section_text(section);
  } else {
    text += section_text("real") + section_text(section);
    const bool f = numeric == Numeric::f32;
    text = replace_calls(text, "GR_C", [f](const std::string& v) { return f ? v + "f" : v; });
    text = replace_all(text, "GR_REAL", f ? "float" : "double");
    text = replace_all(text, "GR_EXP_TERMS", f ? "7" : "13");
  }
  return replace_calls(text, "GR_FN", [&prefix](const std::string& v) { return prefix + "_" + v; });
}

// ---------------------------------------------------------------- the header

namespace {
// A name in a C comment: escaped (no control character, no line of its own), and never its end.
std::string comment_text(const std::string& name) {
  std::string s = printable(name);
  for (std::size_t at = s.find("*/"); at != std::string::npos; at = s.find("*/", at)) s.replace(at, 2, "*\\/");
  return s;
}
}  // namespace

std::string vec3(const Eigen::Vector3d& v, const char* format) {
  return fmt::format("({}, {}, {})", fmt::format(fmt::runtime(format), v[0]), fmt::format(fmt::runtime(format), v[1]),
                     fmt::format(fmt::runtime(format), v[2]));
}

namespace {

// The residual RMS of the models that keep one (and no standard errors).
const Eigen::Vector3d* residual_rms(const Model& model) {
  if (const auto* m = dynamic_cast<const AsymmetricLinearModel*>(&model)) return &m->residual_rms_dps;
  if (const auto* m = dynamic_cast<const PolynomialModel*>(&model)) return &m->residual_rms_dps;
  return nullptr;
}

// The fit's statistics, where the model has them, as comment lines.
std::vector<std::string> fit_lines(const Model& model) {
  std::vector<std::string> lines;
  if (const auto* m = dynamic_cast<const LinearModel*>(&model); m && m->handheld.procedure) {
    const LinearModel::HandheldStats& h = m->handheld;
    lines.push_back(
        fmt::format("fit: a hand-held {} session, {} poses; gravity magnitude SD over the poses {:.5f} m/s^2 "
                    "raw, {:.5f} calibrated",
                    to_string(*h.procedure), h.poses, h.gravity_sd_before_mps2, h.gravity_sd_after_mps2));
    lines.push_back("standard error of b (deg/s): " + vec3(m->bias_sd_dps, "{:.6f}"));
    for (int r = 0; r < 3; ++r)
      lines.push_back(
          fmt::format("standard error of K row {}: {}", "xyz"[r], vec3(m->K_sd.row(r).transpose(), "{:.6f}")));
    if (m->accel_correction())
      lines.push_back("standard error of b_a (m/s^2): " + vec3(h.accel_bias_sd_mps2, "{:.6f}"));
  } else if (const auto* m = dynamic_cast<const LinearModel*>(&model); m && m->plateaus > 0) {
    lines.push_back(fmt::format("fit: {} plateaus, condition number {:.4g}", m->plateaus, m->condition_number));
    lines.push_back("residual RMS (deg/s) x y z: " + vec3(m->residual_rms_dps, "{:.6f}"));
    lines.push_back("standard error of b (deg/s): " + vec3(m->bias_sd_dps, "{:.6f}"));
    for (int r = 0; r < 3; ++r)
      lines.push_back(
          fmt::format("standard error of K row {}: {}", "xyz"[r], vec3(m->K_sd.row(r).transpose(), "{:.6f}")));
  } else if (const Eigen::Vector3d* rms = residual_rms(model)) {
    lines.push_back(
        fmt::format("fit residual RMS (deg/s) x y z: ({:.6f}, {:.6f}, {:.6f}); the model file holds no "
                    "standard errors",
                    (*rms)[0], (*rms)[1], (*rms)[2]));
  } else if (const auto* nn = dynamic_cast<const NnModel*>(&model); nn && !nn->training.epochs.empty()) {
    const TrainSummary& t = nn->training;
    const auto best =
        std::find_if(t.epochs.begin(), t.epochs.end(), [&t](const EpochRecord& e) { return e.epoch == t.best_epoch; });
    if (best != t.epochs.end())
      lines.push_back(
          fmt::format("training: best epoch {}, MSE (scaled targets) train {:.4g}, validation {:.4g}, "
                      "test {:.4g}",
                      t.best_epoch, best->train_mse, best->val_mse, best->test_mse));
  }
  if (lines.empty()) lines.emplace_back("the model file holds no fit statistics");
  return lines;
}

}  // namespace

namespace {

// The cost of each model type's forms on the chips, as tests/firmware/run.sh measured it for the
// demo's model of that type (arm-none-eabi-gcc 12.2 -O2, QEMU 7.2); run.sh fails when its
// measurement leaves these by more than 10 %, so that the headers never state a stale cost.
struct ChipCost {
  const char* type;
  const char* chip;
  Numeric numeric;
  int code_bytes, data_bytes, stack_bytes, instructions;
};
constexpr ChipCost kChipCosts[] = {
    {"linear", "Cortex-M4F", Numeric::f32, 160, 48, 0, 51},
    {"linear", "Cortex-M4F", Numeric::f64, 344, 96, 48, 1357},
    {"linear", "Cortex-M4F", Numeric::q31, 248, 80, 56, 121},
    {"linear", "Cortex-M0", Numeric::f32, 204, 48, 24, 1970},
    {"linear", "Cortex-M0", Numeric::q31, 372, 88, 96, 619},
    {"linear-asym", "Cortex-M4F", Numeric::f32, 400, 388, 4, 120},
    {"linear-asym", "Cortex-M4F", Numeric::f64, 736, 772, 80, 2813},
    {"linear-asym", "Cortex-M4F", Numeric::q31, 588, 656, 88, 273},
    {"linear-asym", "Cortex-M0", Numeric::f32, 516, 388, 56, 3969},
    {"linear-asym", "Cortex-M0", Numeric::q31, 740, 660, 136, 1266},
    {"poly", "Cortex-M4F", Numeric::f32, 852, 252, 128, 546},
    {"poly", "Cortex-M4F", Numeric::f64, 1976, 420, 432, 35961},
    {"poly", "Cortex-M4F", Numeric::q31, 932, 172, 176, 1567},
    {"poly", "Cortex-M0", Numeric::f32, 1136, 256, 144, 26601},
    {"poly", "Cortex-M0", Numeric::q31, 1144, 176, 288, 6344},
    {"table", "Cortex-M4F", Numeric::f32, 484, 720, 88, 1663},
    {"table", "Cortex-M4F", Numeric::f64, 776, 1388, 160, 19909},
    {"table", "Cortex-M4F", Numeric::q31, 1244, 1320, 184, 4957},
    {"table", "Cortex-M0", Numeric::f32, 600, 724, 112, 20546},
    {"table", "Cortex-M0", Numeric::q31, 1632, 1328, 320, 16127},
    {"nn", "Cortex-M4F", Numeric::f32, 564, 254, 304, 931},
    {"nn", "Cortex-M4F", Numeric::f64, 906, 498, 592, 52077},
    {"nn", "Cortex-M4F", Numeric::q31, 1354, 332, 624, 3292},
    {"nn", "Cortex-M0", Numeric::f32, 732, 262, 328, 40988},
    {"nn", "Cortex-M0", Numeric::q31, 1692, 348, 808, 13169},
};

}  // namespace

// ---------------------------------------------------------------- the accelerometer part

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
  return "{" + reals(m.bias_dps, 3) + ", " + reals(m.k_inv_minus_identity, 9) + "}";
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
                                 const std::string& P,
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
  if (q) {
    s += fmt::format("static const int16_t {}_accel_golden_counts[{}][3] = {{\n{}}};\n", p, n, raw_list);
    s += fmt::format("static const int64_t {}_accel_golden_force[{}][3] = {{\n{}}};\n\n", p, n, out_list);
    s += fmt::format(
        "static inline int {0}_accel_self_test(void) {{\n  int failures = 0;\n  unsigned k, i;\n"
        "  for (k = 0; k < {1}u; ++k) {{\n    int32_t f[3];\n    int bad = 0;\n"
        "    {0}_accel_compensate_q({0}_accel_golden_counts[k], f);\n"
        "    for (i = 0; i < 3u; ++i) {{\n      const int64_t d = (int64_t)f[i] - {0}_accel_golden_force[k][i];\n"
        "      if (d > 1 || d < -1) bad = 1;\n    }}\n    failures += bad;\n  }}\n  return failures;\n}}\n\n",
        p, n);
  } else {
    if (a.has_g_sensitivity) {
      // The g-sensitivity's vectors: a raw gyro output beside each face's accelerometer vector.
      std::string g_raw, g_rate;
      for (std::size_t k = 1; k < n; ++k) {
        const Eigen::Vector3d w(30.0 * static_cast<double>(k), -20.0, 10.0 * static_cast<double>(k % 3));
        const Eigen::Vector3d raw = model.bias_dps() + model.K() * w;
        const bool f64 = o.numeric == Numeric::f64;
        const Eigen::Vector3d ax =
            f64 ? seen(golden[k]) : Eigen::Vector3d(seen(golden[k]).cast<float>().cast<double>());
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
    s += fmt::format(
        "static inline int {0}_accel_self_test(void) {{\n  int failures = 0;\n  unsigned k, i;\n"
        "  for (k = 0; k < {1}u; ++k) {{\n    {2} f[3];\n    int bad = 0;\n"
        "    {0}_accel_compensate({0}_accel_golden_mps2[k], f);\n"
        "    for (i = 0; i < 3u; ++i) {{\n      const {2} d = f[i] - {0}_accel_golden_force_mps2[k][i];\n"
        "      if (!(d <= {3}_ACCEL_TOLERANCE_MPS2 && d >= -{3}_ACCEL_TOLERANCE_MPS2)) bad = 1;\n    }}\n"
        "{4}"
        "    failures += bad;\n  }}\n  return failures;\n}}\n\n",
        p, n, real, P,
        a.has_g_sensitivity
            ? fmt::format(
                  "    if (k > 0u) {{\n      {1} w[3];\n"
                  "      (void){0}_compensate_with_g({0}_g_golden_raw_dps[k - 1u], f, w);\n"
                  "      for (i = 0; i < 3u; ++i) {{\n        const {1} e = w[i] - {0}_g_golden_rate_dps[k - 1u][i];\n"
                  "        const {1} lim = {2}_TOLERANCE_DPS + {2}_TOLERANCE_PER_DPS * ({0}_g_golden_rate_dps[k - "
                  "1u][i] < 0 "
                  "? -{0}_g_golden_rate_dps[k - 1u][i] : {0}_g_golden_rate_dps[k - 1u][i]);\n"
                  "        if (!(e <= lim && e >= -lim)) bad = 1;\n      }}\n    }}\n",
                  p, real, P)
            : std::string());
  }
  return s;
}

// The accelerometer part of a header: its data, its functions, its golden vectors and self-test,
// after measuring the form against the library; refused above its tolerance.
std::string accel_text(const LinearModel& model, const ExportOptions& o, const std::string& P) {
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

  std::string s = "\n/* ---- the accelerometer part (hand-held calibration): f = K_a^-1 (a - b_a) ---- */\n\n";
  s += fmt::format(
      "/* Against gyrocal's double precision over {} inputs within +-{:.4g} m/s^2: at most {:.3g} {} (tolerance "
      "{:g}). */\n",
      golden.size() + kDraws, range_mps2, worst, unit, tolerance);
  if (q) {
    s += fmt::format("#define {}_ACCEL_LSB_PER_G {}\n", P, c_double(o.accel_lsb_per_g));
    s += fmt::format("static const {0}_q_linear_model {0}_accel_model = {{{1}}};\n\n", p, affine_init(qm.map));
    s += fmt::format(
        "/* The specific force of one sample: int16 counts at {1}_ACCEL_LSB_PER_G in, int32 in units of\n"
        " * 2^-16 m/s^2 (Q16.16) out, on the calibrated axes. force may not overlap accel_counts. */\n"
        "static inline void {0}_accel_compensate_q(const int16_t accel_counts[3], int32_t force[3]) {{\n"
        "  (void){0}_q_linear(&{0}_accel_model, accel_counts, force);\n}}\n\n",
        p, P);
  } else {
    const bool f64 = o.numeric == Numeric::f64;
    s += fmt::format("#define {}_ACCEL_TOLERANCE_MPS2 {}\n", P,
                     f64 ? c_double(tolerance) : c_float(static_cast<float>(tolerance)));
    s += fmt::format(
        "/* b_a (m/s^2) and K_a^-1 - I, in the kernel's linear structure */\n"
        "static const {0}_linear_model {0}_accel_model = {1};\n\n",
        p, f64 ? accel_init<double>(a) : accel_init<float>(a));
    s += fmt::format(
        "/* The specific force of one sample, m/s^2 on the calibrated axes. force_mps2 may be accel_mps2. */\n"
        "static inline void {0}_accel_compensate(const {1} accel_mps2[3], {1} force_mps2[3]) {{\n"
        "  (void){0}_linear(&{0}_accel_model, accel_mps2, force_mps2);\n}}\n\n",
        p, real);
    if (a.has_g_sensitivity) {
      s += fmt::format(
          "/* The gyro's g-sensitivity G, deg/s per m/s^2, row-major */\nstatic const {} {}_g_sensitivity[9] = {};\n\n",
          real, p, f64 ? g_init<double>(a) : g_init<float>(a));
      s += fmt::format(
          "/* The compensated rate of one sample with the gyro's g-sensitivity removed first; force_mps2 is the\n"
          " * same sample's {0}_accel_compensate output. Returns the flags of {0}_compensate. */\n"
          "static inline unsigned {0}_compensate_with_g(const {1} raw_dps[3], const {1} force_mps2[3], {1} "
          "rate_dps[3]) {{\n"
          "  {1} d[3];\n  d[0] = raw_dps[0];\n  d[1] = raw_dps[1];\n  d[2] = raw_dps[2];\n"
          "  {0}_remove_g({0}_g_sensitivity, force_mps2, d);\n  return {0}_compensate(d, rate_dps);\n}}\n\n",
          p, real);
    }
  }
  return s + accel_self_test_text(model, o, P, golden);
}

}  // namespace

namespace {

// The golden vectors as the header stores them (the library's rates in the form's own type), and
// the header's own self-test run on this host over them: the exact comparison the C code makes.
struct Goldens {
  std::string raw_list, rate_list, flag_list;
  std::size_t n = 0;
};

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

// The header's first comment: provenance, the input contract, the fit, the accuracy, the cost.
std::string header_comment(const Model& model, const ExportOptions& o, const CHeader& h) {
  const bool q = o.numeric == Numeric::q31;
  const std::string& p = o.prefix;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  std::string s;
  s += fmt::format("/* {}: gyro compensation by a {} model, {} form.\n",
                   o.header_name.empty() ? p + ".h" : comment_text(o.header_name), model.type(), to_string(o.numeric));
  s += " *\n";
  s += fmt::format(" * Written by gyrocal {} (gyrocal export --format c --numeric {}).\n", kVersion,
                   to_string(o.numeric));
  s += fmt::format(" * Model file: {} (format {}, type {})\n",
                   o.model_name.empty() ? "(not named)" : comment_text(o.model_name), format_tag("model", 1),
                   model.type());
  if (!o.model_sha256.empty()) s += fmt::format(" * SHA-256 of the model file: {}\n", o.model_sha256);
  s += " *\n * Input contract\n";
  if (q) {
    s += fmt::format(" *   raw_counts: int16 counts of the gyro on its own axes x, y, z, at {:g} LSB/(deg/s)\n",
                     o.lsb_per_dps);
    s += " *   rate: int32 in units of 2^-16 deg/s (Q16.16: q31 with a full scale of 32768 deg/s), on the\n"
         " *   calibrated axes x, y, z; rounded to nearest, saturated to +-(2^31 - 1)\n";
  } else {
    s += fmt::format(" *   raw_dps: {} deg/s, the gyro's output on its own axes x, y, z", real);
    s += o.lsb_per_dps > 0 ? fmt::format(" (counts / {:g} LSB/(deg/s))\n", o.lsb_per_dps) : "\n";
    s += fmt::format(" *   rate_dps: {} deg/s on the calibrated axes x, y, z\n", real);
  }
  s += fmt::format(" *   valid raw outputs (deg/s): x {:+.6g} to {:+.6g}, y {:+.6g} to {:+.6g}, z {:+.6g} to {:+.6g}\n",
                   h.range.low_dps[0], h.range.high_dps[0], h.range.low_dps[1], h.range.high_dps[1], h.range.low_dps[2],
                   h.range.high_dps[2]);
  s += fmt::format(" *   ({})\n", h.range.source);
  s += " *   flags returned: bit i (1, 2, 4) when axis i lay in the blind zone and was mapped to 0;\n"
       " *   bit 3 (8) when the input is outside what this form evaluates (the rate is then the linear inverse)\n";
  if (const AccelCorrection* ac = model.accel_correction()) {
    s += " *   accel_mps2: the accelerometer on its own axes, m/s^2";
    s += q ? fmt::format(" (int16 counts at {:g} LSB/g; force out in 2^-16 m/s^2)\n", o.accel_lsb_per_g) : "\n";
    s += fmt::format(" *   {}_accel_compensate gives the specific force on the calibrated axes", p);
    s += ac->has_g_sensitivity
             ? fmt::format("; {}_compensate_with_g removes\n *   the gyro's g-sensitivity with it\n", p)
             : std::string("\n");
  }
  s += " *\n * The fit\n";
  for (const std::string& line : fit_lines(model)) s += " *   " + line + "\n";
  s += " *\n * Accuracy against gyrocal's double-precision compensation\n";
  if (q)
    s += fmt::format(" *   tolerance: 1 output LSB (2^-16 deg/s) for the same counts; measured maximum {:.3f} LSB\n",
                     h.accuracy.max_error_lsb);
  else
    s += fmt::format(" *   tolerance: {}; measured maximum {:.3g} deg/s ({:.0f} % of the tolerance at most)\n",
                     tolerance_text(o.numeric), h.accuracy.max_error_dps, 100 * h.accuracy.tolerance_used);
  s += fmt::format(" *   over {} inputs: the {} golden vectors and uniform draws from the valid range\n",
                   h.accuracy.inputs, h.golden_vectors);
  if (h.accuracy.flag_differences > 0)
    s += fmt::format(" *   flags differ from gyrocal's on {} of them (at the edge of a blind band)\n",
                     h.accuracy.flag_differences);
  if (model.type() == "nn") {
    if (q)
      s += " *   tanh: fixed point, error below 2e-9 (measured by gyrocal's tests)\n";
    else
      s += fmt::format(" *   tanh: this header's own, maximum error {} (measured by gyrocal's tests)\n",
                       o.numeric == Numeric::f64 ? "4e-16" : "2e-7");
  }
  s += fmt::format(" *   self-test: {}_self_test() returns the number of golden vectors outside the tolerance\n", p);
  s += fmt::format(" *   the tolerances of the three forms: f64 {}, f32 {} over the valid range, q31 {}\n",
                   tolerance_text(Numeric::f64), tolerance_text(Numeric::f32), tolerance_text(Numeric::q31));
  s += " *\n * Cost, measured by gyrocal's firmware test for the demo's model of this type (QEMU, instructions\n"
       " * executed per sample; arm-none-eabi-gcc 12.2 -O2; no static RAM; this header's model data: ";
  s += fmt::format("{} bytes)\n", h.data_bytes);
  for (const ChipCost& c : kChipCosts)
    if (c.type == model.type() && c.numeric == o.numeric)
      s += fmt::format(" *   {}: {} bytes of code, {} of data, {} of stack at most, {} instructions per sample\n",
                       c.chip, c.code_bytes, c.data_bytes, c.stack_bytes, c.instructions);
  s += " *\n * C99, no heap, no recursion, no variable-length arrays, only <stdint.h>. Compiles as C++.\n */\n";
  return s;
}

// The interface: one sample and a block of samples.
std::string interface_text(const ExportOptions& o, const std::string& fn) {
  const std::string& p = o.prefix;
  if (o.numeric == Numeric::q31)
    return fmt::format(
        "/* The compensated rate of one sample; returns its flags. rate may not overlap raw_counts. */\n"
        "static inline unsigned {0}_compensate_q(const int16_t raw_counts[3], int32_t rate[3]) {{\n"
        "  return {1}(&{0}_model, raw_counts, rate);\n}}\n\n"
        "/* n samples interleaved x, y, z (a FIFO block); flags[k] gets sample k's flags unless flags is 0.\n"
        " * Returns the flags of all samples or-ed. */\n"
        "static inline unsigned {0}_compensate_q_block(const int16_t* raw_counts, int32_t* rate, uint32_t n, uint8_t* "
        "flags) {{\n"
        "  unsigned all = 0u;\n  uint32_t k;\n"
        "  for (k = 0; k < n; ++k) {{\n"
        "    const unsigned f = {1}(&{0}_model, raw_counts + 3u * k, rate + 3u * k);\n"
        "    if (flags) flags[k] = (uint8_t)f;\n    all |= f;\n  }}\n  return all;\n}}\n\n",
        p, fn);
  return fmt::format(
      "/* The compensated rate of one sample; returns its flags. rate_dps may be raw_dps. */\n"
      "static inline unsigned {0}_compensate(const {2} raw_dps[3], {2} rate_dps[3]) {{\n"
      "  return {1}(&{0}_model, raw_dps, rate_dps);\n}}\n\n"
      "/* n samples interleaved x, y, z (a FIFO block); flags[k] gets sample k's flags unless flags is 0.\n"
      " * Returns the flags of all samples or-ed. rate_dps may be raw_dps. */\n"
      "static inline unsigned {0}_compensate_block(const {2}* raw_dps, {2}* rate_dps, uint32_t n, uint8_t* flags) "
      "{{\n"
      "  unsigned all = 0u;\n  uint32_t k;\n"
      "  for (k = 0; k < n; ++k) {{\n"
      "    const unsigned f = {1}(&{0}_model, raw_dps + 3u * k, rate_dps + 3u * k);\n"
      "    if (flags) flags[k] = (uint8_t)f;\n    all |= f;\n  }}\n  return all;\n}}\n\n",
      p, fn, o.numeric == Numeric::f64 ? "double" : "float");
}

// The golden vectors and the self-test over them.
std::string self_test_text(const ExportOptions& o, const std::string& P, const Goldens& g, bool has_accel) {
  const std::string& p = o.prefix;
  const bool q = o.numeric == Numeric::q31;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  std::string s =
      fmt::format("/* ---- the self-test: {} golden vectors computed by gyrocal in double ---- */\n\n", g.n);
  if (q) {
    s += fmt::format("static const int16_t {}_golden_counts[{}][3] = {{\n{}}};\n", p, g.n, g.raw_list);
    s += fmt::format("static const int64_t {}_golden_rate[{}][3] = {{\n{}}};\n", p, g.n, g.rate_list);
  } else {
    s += fmt::format("static const {} {}_golden_raw_dps[{}][3] = {{\n{}}};\n", real, p, g.n, g.raw_list);
    s += fmt::format("static const {} {}_golden_rate_dps[{}][3] = {{\n{}}};\n", real, p, g.n, g.rate_list);
  }
  s += fmt::format("static const uint8_t {}_golden_flags[{}] = {{{}}};\n\n", p, g.n, g.flag_list);
  s += fmt::format(
      "/* The number of golden vectors whose rate or flags miss the tolerance: 0 when the header works. */\n"
      "static inline int {}_self_test(void) {{\n  int failures = 0;\n  unsigned k, i;\n"
      "  for (k = 0; k < {}u; ++k) {{\n",
      p, g.n);
  if (q)
    s += fmt::format(
        "    int32_t rate[3];\n    int bad = {0}_compensate_q({0}_golden_counts[k], rate) != {0}_golden_flags[k];\n"
        "    for (i = 0; i < 3u; ++i) {{\n"
        "      const int64_t d = (int64_t)rate[i] - {0}_golden_rate[k][i];\n"
        "      if (d > 1 || d < -1) bad = 1;\n    }}\n",
        p);
  else
    s += fmt::format(
        "    {1} rate[3];\n    int bad = {0}_compensate({0}_golden_raw_dps[k], rate) != {0}_golden_flags[k];\n"
        "    for (i = 0; i < 3u; ++i) {{\n"
        "      const {1} g = {0}_golden_rate_dps[k][i];\n"
        "      const {1} d = rate[i] - g;\n"
        "      const {1} limit = {2}_TOLERANCE_DPS + {2}_TOLERANCE_PER_DPS * (g < 0 ? -g : g);\n"
        "      if (!(d <= limit && d >= -limit)) bad = 1;\n    }}\n",
        p, real, P);
  s += "    failures += bad;\n  }\n";
  if (has_accel) s += fmt::format("  failures += {}_accel_self_test();\n", p);
  s += "  return failures;\n}\n\n";
  return s;
}

}  // namespace

CHeader export_c_header(const Model& model, const ExportOptions& o) {
  o.validate();
  check_c_prefix(o.prefix);
  const std::unique_ptr<Compensator> form = make_compensator(model, o);
  CHeader h;
  h.range = export_range(model, o);
  const std::vector<Eigen::Vector3d> golden = golden_inputs(model, h.range);
  h.accuracy = measure(model, *form, o, h.range, golden);
  h.golden_vectors = golden.size();
  h.data_bytes = form->data_bytes();
  const bool q = o.numeric == Numeric::q31;
  if (h.accuracy.inputs == 0) throw Error("the model gives no finite rate anywhere in its range");
  if (!(h.accuracy.tolerance_used <= 1)) {
    const double error = q ? h.accuracy.max_error_lsb : h.accuracy.max_error_dps;
    const std::string at = vec3(h.accuracy.worst_raw_dps);
    throw Error(fmt::format("the {} form of this {} model {}{}", to_string(o.numeric), model.type(),
                            std::isfinite(error)
                                ? fmt::format("differs from the library by {:.3g} {} at raw {} deg/s, above its "
                                              "tolerance of {}",
                                              error, q ? "output LSB" : "deg/s", at, tolerance_text(o.numeric))
                                : fmt::format("gives no finite rate at raw {} deg/s, where the library gives one", at),
                            o.numeric == Numeric::f64 ? "" : ": use --numeric f64"));
  }
  const Goldens goldens = golden_vectors(model, *form, o, golden);

  const std::string& p = o.prefix;
  std::string P = p;
  std::transform(P.begin(), P.end(), P.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  std::string s = header_comment(model, o, h);
  s += fmt::format("#ifndef {0}_H\n#define {0}_H\n\n#include <stdint.h>\n\n", P);
  s += fmt::format("#define {}_FLAG_OUT_OF_RANGE 8u\n", P);
  if (q) {
    s += fmt::format("#define {}_RATE_FRACTION_BITS 16 /* rate_dps = rate / 65536.0 */\n", P);
    s += fmt::format("#define {}_LSB_PER_DPS {}\n", P, c_double(o.lsb_per_dps));
  } else if (o.numeric == Numeric::f32) {
    // in the header's own type, so that float code stays in float
    s += fmt::format("#define {}_TOLERANCE_DPS {}\n", P, c_float(static_cast<float>(kF32ToleranceDps)));
    s += fmt::format("#define {}_TOLERANCE_PER_DPS {} /* of the rate: tolerance = TOLERANCE_DPS + this |rate| */\n", P,
                     c_float(static_cast<float>(kF32RelativeTolerance)));
  } else {
    s += fmt::format("#define {}_TOLERANCE_DPS {}\n", P, c_double(kF64ToleranceDps));
    s += fmt::format("#define {}_TOLERANCE_PER_DPS 0.0 /* f64: the tolerance does not grow with the rate */\n", P);
  }
  s += "\n/* ---- the kernel (gyrocal's runtime, kernels.inc) ---- */\n\n";
  s += kernel_text(p, o.numeric, form->section());
  s += "\n/* ---- the model ---- */\n\n";
  s += form->c_definitions(p);
  s += "\n/* ---- the interface ---- */\n\n";
  s += interface_text(o, p + "_" + form->kernel());
  const auto* linear = dynamic_cast<const LinearModel*>(&model);
  const bool has_accel = linear && linear->accel_correction();
  if (has_accel) s += accel_text(*linear, o, P);
  s += self_test_text(o, P, goldens, has_accel);
  s += fmt::format("#endif /* {}_H */\n", P);
  h.text = std::move(s);
  return h;
}
}  // namespace gyrocal
