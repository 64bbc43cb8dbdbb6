#include "gyrocal/models/asymmetric.hpp"

#include <Eigen/LU>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"

#include "fit_internal.hpp"

namespace gyrocal {

// ---------------------------------------------------------------- linear-asym

AsymmetricLinearModel::AsymmetricLinearModel(const Eigen::Vector3d& b,
                                             const Eigen::Matrix3d& K,
                                             const Eigen::Vector3d& sp,
                                             const Eigen::Vector3d& sn)
    : bias_dps_(b), K_(K), scale_pos_(sp), scale_neg_(sn) {
  for (int i = 0; i < 3; ++i) K_(i, i) = 0.5 * (sp[i] + sn[i]);
  const auto put = [](double out[9], const Eigen::Matrix3d& M) {
    const Eigen::Matrix3d E = M.fullPivLu().inverse() - Eigen::Matrix3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out[3 * r + c] = E(r, c);
  };
  for (int i = 0; i < 3; ++i) kernel_.bias_dps[i] = b[i];
  put(kernel_.mean_inv, K_);
  for (unsigned s = 0; s < 8; ++s) {
    Eigen::Matrix3d M = K_;
    for (int i = 0; i < 3; ++i) M(i, i) = (s >> i) & 1u ? sp[i] : sn[i];
    put(kernel_.octant_inv[s], M);
  }
}

Eigen::Vector3d AsymmetricLinearModel::output_dps(const Eigen::Vector3d& w) const {
  Eigen::Matrix3d M = K_;
  for (int i = 0; i < 3; ++i) M(i, i) = w[i] >= 0 ? scale_pos_[i] : scale_neg_[i];
  return bias_dps_ + M * w;
}

Eigen::Vector3d AsymmetricLinearModel::rate_dps(const Eigen::Vector3d& raw) const {
  // The model is linear once the signs of w are known: from the mean scale factors, the inverse
  // of the octant of the estimate until its signs stop changing (two passes in practice).
  Eigen::Vector3d w;
  runtime::f64::asym(&kernel_, raw.data(), w.data());
  return w;
}

Json AsymmetricLinearModel::to_json() const {
  Eigen::Matrix3d cross = K_;
  for (int i = 0; i < 3; ++i) cross(i, i) = 0;
  return {{"format", format_tag("model", 1)},
          {"type", kType},
          {"bias_dps", gyrocal::to_json(bias_dps_)},
          {"K_cross", gyrocal::to_json(cross)},
          {"scale_pos", gyrocal::to_json(scale_pos_)},
          {"scale_neg", gyrocal::to_json(scale_neg_)},
          {"residual_rms_dps", gyrocal::to_json(residual_rms_dps)}};
}

std::string AsymmetricLinearModel::summary() const {
  std::string s = "linear model with separate positive and negative scale factors (15 parameters)\n";
  for (int i = 0; i < 3; ++i) {
    const double asym_ppm = 1e6 * (scale_pos_[i] - scale_neg_[i]) / (0.5 * (scale_pos_[i] + scale_neg_[i]));
    s += fmt::format(
        "  {}: bias {:+.5f} deg/s, scale + {:.6f} / - {:.6f} (asymmetry {:+.0f} ppm), residual RMS {:.5f} deg/s\n",
        axis_letter(i), bias_dps_[i], scale_pos_[i], scale_neg_[i], asym_ppm, residual_rms_dps[i]);
  }
  return s;
}

std::unique_ptr<Model> AsymmetricLinearModel::read(const Json& doc, const std::string& source) {
  const JsonObject o(doc, source);
  const Eigen::Vector3d sp = o.vector3("scale_pos"), sn = o.vector3("scale_neg");
  if (!((sp.array() > 0).all() && (sn.array() > 0).all())) o.fail("scale_pos", "positive scale factors");
  const Eigen::Matrix3d cross = o.matrix3("K_cross");
  // The scale matrix of every octant of rate signs must be invertible.
  for (unsigned signs = 0; signs < 8; ++signs) {
    Eigen::Matrix3d M = cross;
    for (int i = 0; i < 3; ++i) M(i, i) = (signs >> i) & 1u ? sp[i] : sn[i];
    require_invertible(M, source, "K_cross with scale_pos and scale_neg");
  }
  auto m = std::make_unique<AsymmetricLinearModel>(o.vector3("bias_dps"), cross, sp, sn);
  m->residual_rms_dps = o.vector3_or("residual_rms_dps", Eigen::Vector3d::Zero());
  return m;
}

AsymmetricLinearModel fit_linear_asym(const PlateauTable& means) {
  internal::require_both_signs(means, AsymmetricLinearModel::kType);
  const Eigen::Index n = static_cast<Eigen::Index>(means.rows.size());
  Eigen::Vector3d b, sp, sn, rms;
  Eigen::Matrix3d K = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) {
    Eigen::MatrixXd A(n, 5);
    Eigen::VectorXd y(n);
    for (Eigen::Index r = 0; r < n; ++r) {
      const Plateau& p = means.rows[static_cast<std::size_t>(r)];
      const double w = p.true_dps[i];
      A(r, 0) = 1;
      A(r, 1) = std::max(w, 0.0);
      A(r, 2) = std::min(w, 0.0);
      A(r, 3) = p.true_dps[(i + 1) % 3];
      A(r, 4) = p.true_dps[(i + 2) % 3];
      y[r] = p.raw_dps[i];
    }
    const Eigen::VectorXd x = internal::solve_constrained(A, y, means.label(), "linear-asym model");
    b[i] = x[0];
    sp[i] = x[1];
    sn[i] = x[2];
    K(i, (i + 1) % 3) = x[3];
    K(i, (i + 2) % 3) = x[4];
    rms[i] = std::sqrt((A * x - y).squaredNorm() / static_cast<double>(n));
  }
  AsymmetricLinearModel m(b, K, sp, sn);
  m.residual_rms_dps = rms;
  return m;
}

ModelType linear_asym_model_type() {
  return plain_model_type<AsymmetricLinearModel>(
      AsymmetricLinearModel::kType,
      "bias, cross-axis terms and separate scale factors for positive and negative rates (15 parameters)",
      fit_linear_asym);
}

}  // namespace gyrocal
