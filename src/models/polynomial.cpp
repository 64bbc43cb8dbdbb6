#include "gyrocal/models/polynomial.hpp"

#include <Eigen/LU>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/runtime/runtime.hpp"

#include "fit_internal.hpp"

namespace gyrocal {

// ---------------------------------------------------------------- poly

struct PolynomialModel::Kernel {
  std::vector<double> coefficients_dps;  // row-major: axis, then term
  runtime::f64::poly_model m{};
};

PolynomialModel::PolynomialModel(const Eigen::Vector3d& b,
                                 const Eigen::Matrix3d& K,
                                 double rate_scale_dps,
                                 const Eigen::MatrixXd& c)
    : bias_dps_(b), K_(K), rate_scale_dps_(rate_scale_dps), coefficients_(c) {
  Eigen::FullPivLU<Eigen::Matrix3d> lu(K_);
  if (!lu.isInvertible()) throw Error("the scale-factor matrix K is singular");
  K_inv_ = lu.inverse();
  if (!(rate_scale_dps_ > 0)) throw Error("the polynomial's rate scale must be > 0 deg/s");
  auto k = std::make_shared<Kernel>();
  for (int i = 0; i < 3; ++i) {
    k->m.bias_dps[i] = bias_dps_[i];
    for (int j = 0; j < 3; ++j) {
      k->m.k[3 * i + j] = K_(i, j);
      k->m.k_inv[3 * i + j] = K_inv_(i, j);
    }
    for (Eigen::Index t = 0; t < coefficients_.cols(); ++t) k->coefficients_dps.push_back(coefficients_(i, t));
  }
  k->m.rate_scale_dps = rate_scale_dps_;
  k->m.tolerance = runtime::f64::poly_tolerance;
  k->m.terms = static_cast<unsigned>(coefficients_.cols());
  k->m.coefficients_dps = k->coefficients_dps.data();
  kernel_ = std::move(k);
}

Eigen::Vector3d PolynomialModel::output_dps(const Eigen::Vector3d& w) const {
  Eigen::Vector3d y = bias_dps_ + K_ * w;
  for (int i = 0; i < 3; ++i) {
    const double u = w[i] / rate_scale_dps_;
    double power = u * u * u;
    for (Eigen::Index m = 0; m < coefficients_.cols(); ++m, power *= u * u) y[i] += coefficients_(i, m) * power;
  }
  return y;
}

Eigen::Vector3d PolynomialModel::rate_dps(const Eigen::Vector3d& raw) const {
  Eigen::Vector3d w;
  if (runtime::f64::poly(&kernel_->m, raw.data(), w.data()) & runtime::kOutOfRange)
    return Eigen::Vector3d::Constant(NAN);
  return w;
}

Json PolynomialModel::to_json() const {
  return {{"format", format_tag("model", 1)},
          {"type", kType},
          {"degree", degree()},
          {"bias_dps", gyrocal::to_json(bias_dps_)},
          {"K", gyrocal::to_json(K_)},
          {"rate_scale_dps", rate_scale_dps_},
          {"odd_coefficients_dps", gyrocal::to_json(coefficients_)},
          {"residual_rms_dps", gyrocal::to_json(residual_rms_dps)}};
}

std::string PolynomialModel::summary() const {
  std::string s = fmt::format(
      "linear model plus odd terms up to degree {} of each axis' rate ({} parameters), "
      "u = rate / {:g} deg/s\n",
      degree(), parameter_count(), rate_scale_dps_);
  for (int i = 0; i < 3; ++i) {
    s += fmt::format("  {}: bias {:+.5f} deg/s, scale {:.6f}", axis_letter(i), bias_dps_[i], K_(i, i));
    for (Eigen::Index m = 0; m < coefficients_.cols(); ++m)
      s += fmt::format(", u^{} {:+.5f} deg/s", 2 * m + 3, coefficients_(i, m));
    s += fmt::format(", residual RMS {:.5f} deg/s\n", residual_rms_dps[i]);
  }
  return s;
}

std::unique_ptr<Model> PolynomialModel::read(const Json& doc, const std::string& source) {
  const JsonObject o(doc, source);
  const int degree = static_cast<int>(o.integer_in("degree", 3, 15));
  if (degree % 2 == 0) o.fail("degree", "an odd degree from 3 to 15");
  const int terms = (degree - 1) / 2;
  const Eigen::MatrixXd coefficients = o.matrix("odd_coefficients_dps", 3, terms);
  const double scale = o.positive("rate_scale_dps");
  const Eigen::Matrix3d K = o.matrix3("K");
  require_invertible(K, source, "K");
  auto m = std::make_unique<PolynomialModel>(o.vector3("bias_dps"), K, scale, coefficients);
  m->residual_rms_dps = o.vector3_or("residual_rms_dps", Eigen::Vector3d::Zero());
  return m;
}

PolynomialModel fit_poly(const PlateauTable& means, int degree) {
  if (degree < 3 || degree % 2 == 0 || degree > 15) throw_usage("--degree: expected an odd degree from 3 to 15");
  internal::require_both_signs(means, PolynomialModel::kType);
  const Eigen::Index n = static_cast<Eigen::Index>(means.rows.size());
  const int terms = (degree - 1) / 2;
  double scale = 0;
  for (const Plateau& p : means.rows) scale = std::max(scale, p.true_dps.cwiseAbs().maxCoeff());
  Eigen::Vector3d b, rms;
  Eigen::Matrix3d K;
  Eigen::MatrixXd c(3, terms);
  for (int i = 0; i < 3; ++i) {
    Eigen::MatrixXd A(n, 4 + terms);
    Eigen::VectorXd y(n);
    for (Eigen::Index r = 0; r < n; ++r) {
      const Plateau& p = means.rows[static_cast<std::size_t>(r)];
      A(r, 0) = 1;
      A.block(r, 1, 1, 3) = p.true_dps.transpose();
      const double u = p.true_dps[i] / scale;
      double power = u * u * u;
      for (int m = 0; m < terms; ++m, power *= u * u) A(r, 4 + m) = power;
      y[r] = p.raw_dps[i];
    }
    const Eigen::VectorXd x =
        internal::solve_constrained(A, y, means.label(), fmt::format("degree-{} polynomial", degree));
    b[i] = x[0];
    K.row(i) = x.segment(1, 3).transpose();
    c.row(i) = x.tail(terms).transpose();
    rms[i] = std::sqrt((A * x - y).squaredNorm() / static_cast<double>(n));
  }
  if (!b.allFinite() || !c.allFinite())
    throw_at(means.label(), 0, "the least-squares fit overflows: the plateau means hold values too large for a gyro");
  require_invertible(K, means.label(), "the fitted K");
  PolynomialModel m(b, K, scale, c);
  m.residual_rms_dps = rms;
  return m;
}

ModelType poly_model_type() {
  return {PolynomialModel::kType, "bias, K and odd polynomial terms of each axis' rate (--degree 3: 15 parameters)",
          [](const FitData& data, const Json& settings) -> std::unique_ptr<Model> {
            int degree = 3;
            if (settings.is_object())
              for (const auto& [key, value] : settings.items()) {
                if (key != "degree" || !value.is_number_integer()) throw_usage("the poly model takes --degree only");
                degree = value.get<int>();
              }
            return std::make_unique<PolynomialModel>(fit_poly(data.means, degree));
          },
          &PolynomialModel::read};
}

}  // namespace gyrocal
