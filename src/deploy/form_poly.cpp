// The export of the polynomial model: the linear inverse, then odd terms of the rate over its
// rate scale, inverted by Newton's method (kernels.inc, section poly).
#include "gyrocal/models/polynomial.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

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
  std::size_t data_bytes() const override { return sizeof(this->model_data) + coefficients_.size() * sizeof(R); }

 private:
  std::vector<R> coefficients_;
};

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
  std::string c_definitions(const std::string& p) const override {
    std::string s = fmt::format("static const int64_t {}_coefficients[{}] = {};\n", p, coefficients_.size(),
                                i64s(coefficients_.data(), coefficients_.size()));
    return s + model_init(p, "q_poly_model",
                          fmt::format("{{{}, {}, {}, {}, {}u, {}_coefficients}}", affine_init(model_data.linear),
                                      i32s(model_data.k_inv, 9), model_data.inv_scale, c_i64(model_data.w_limit),
                                      model_data.terms, p));
  }
  std::string kernel() const override { return "q_poly"; }
  std::size_t data_bytes() const override { return sizeof(model_data) + coefficients_.size() * sizeof(std::int64_t); }

 private:
  std::vector<std::int64_t> coefficients_;
};

// The outputs at +-W, the polynomial's rate scale: its calibrated range.
ExportRange calibrated_range(const Model& model) {
  const auto& p = model_as<PolynomialModel>(model);
  ExportRange r;
  const double W = p.rate_scale_dps();
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    w[i] = W;
    const double hi = p.output_dps(w)[i];
    w[i] = -W;
    const double lo = p.output_dps(w)[i];
    r.low_dps[i] = std::min(lo, hi);
    r.high_dps[i] = std::max(lo, hi);
  }
  r.source = fmt::format("the outputs at +-{:g} deg/s, the polynomial's rate scale (its calibrated range)", W);
  return r;
}

template <class M>
constexpr bool kPolyOrder = in_order({offsetof(M, bias_dps), offsetof(M, k), offsetof(M, k_inv),
                                      offsetof(M, rate_scale_dps), offsetof(M, tolerance), offsetof(M, terms),
                                      offsetof(M, coefficients_dps)});
static_assert(kPolyOrder<rt::f64::poly_model> && kPolyOrder<rt::f32::poly_model>,
              "PolyForm::c_definitions writes the fields of poly_model in another order");
using QPoly = rt::q31::q_poly_model;
static_assert(in_order({offsetof(QPoly, linear), offsetof(QPoly, k_inv), offsetof(QPoly, inv_scale),
                        offsetof(QPoly, w_limit), offsetof(QPoly, terms), offsetof(QPoly, coefficients)}),
              "QPolyForm::c_definitions writes the fields of q_poly_model in another order");

}  // namespace

ExportType poly_export_type() {
  return {.model = PolynomialModel::kType,
          .make = make_form<PolyForm, QPolyForm, PolynomialModel>,
          .calibrated_range = calibrated_range,
          .fit_lines = [](const Model& m) { return residual_rms_lines(model_as<PolynomialModel>(m).residual_rms_dps); },
          .zero_rate_output = [](const Model& m) { return model_as<PolynomialModel>(m).bias_dps(); }};
}

}  // namespace gyrocal
