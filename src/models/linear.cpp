#include "gyrocal/models/linear.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lsq.hpp"

// out may not alias in (Model::rate_dps_batch, rate_dps_rows): the loop after this vectorizes (not
// under AddressSanitizer, whose checks of every access keep clang from it).
#if defined(__clang__)
#if !__has_feature(address_sanitizer)
#define GYROCAL_NO_ALIAS_LOOP _Pragma("clang loop vectorize(assume_safety)")
#else
#define GYROCAL_NO_ALIAS_LOOP
#endif
#elif defined(__GNUC__)
#define GYROCAL_NO_ALIAS_LOOP _Pragma("GCC ivdep")
#else
#define GYROCAL_NO_ALIAS_LOOP
#endif

namespace gyrocal {

LinearModel::LinearModel(const Eigen::Vector3d& bias_dps, const Eigen::Matrix3d& K) : bias_dps_(bias_dps), K_(K) {
  Eigen::FullPivLU<Eigen::Matrix3d> lu(K_);
  if (!lu.isInvertible()) throw Error("the scale-factor matrix K is singular and cannot be inverted for compensation");
  K_inv_ = lu.inverse();
  for (int i = 0; i < 3; ++i) {
    kernel_.bias_dps[i] = bias_dps_[i];
    for (int j = 0; j < 3; ++j) kernel_.k_inv_minus_identity[3 * i + j] = K_inv_(i, j) - (i == j ? 1.0 : 0.0);
  }
}

void LinearModel::set_accel(const Eigen::Vector3d& bias_mps2, const Eigen::Matrix3d& K_a) {
  require_invertible(K_a, "the accelerometer part", "K_a");
  AccelCorrection a;
  a.bias_mps2 = bias_mps2;
  a.K = K_a;
  a.K_inv = K_a.inverse();
  if (accel_) {
    a.has_g_sensitivity = accel_->has_g_sensitivity;
    a.g_sensitivity_dps_per_mps2 = accel_->g_sensitivity_dps_per_mps2;
  }
  accel_ = a;
}

void LinearModel::set_g_sensitivity(const Eigen::Matrix3d& G) {
  if (!accel_) throw Error("the g-sensitivity needs the accelerometer part");
  if (!G.allFinite()) throw Error("the g-sensitivity is not finite");
  accel_->has_g_sensitivity = true;
  accel_->g_sensitivity_dps_per_mps2 = G;
}

void LinearModel::rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned) const {
  const double* const x = in[0];
  const double* const y = in[1];
  const double* const z = in[2];
  double* const wx = out[0];
  double* const wy = out[1];
  double* const wz = out[2];
  GYROCAL_NO_ALIAS_LOOP
  for (std::size_t r = 0; r < n; ++r) {
    const double raw[3] = {x[r], y[r], z[r]};
    double w[3];
    runtime::f64::linear(&kernel_, raw, w);
    wx[r] = w[0];
    wy[r] = w[1];
    wz[r] = w[2];
  }
}

void LinearModel::rate_dps_rows(const double* in, double* out, std::size_t n, unsigned) const {
  // the kernel reads and writes one row of three: the same function, and bits, as rate_dps_batch
  GYROCAL_NO_ALIAS_LOOP
  for (std::size_t r = 0; r < n; ++r) runtime::f64::linear(&kernel_, in + 3 * r, out + 3 * r);
}

Json LinearModel::to_json() const {
  Json doc = {{"format", format_tag("model", 1)},
              {"type", kType},
              {"bias_dps", gyrocal::to_json(bias_dps_)},
              {"K", gyrocal::to_json(K_)}};
  if (plateaus > 0)
    doc["fit"] = {{"plateaus", plateaus},
                  {"condition_number", condition_number},
                  {"residual_rms_dps", gyrocal::to_json(residual_rms_dps)},
                  {"bias_sd_dps", gyrocal::to_json(bias_sd_dps)},
                  {"K_sd", gyrocal::to_json(K_sd)}};
  if (handheld.procedure)
    doc["fit"] = {{"procedure", to_string(*handheld.procedure)},
                  {"poses", handheld.poses},
                  {"bias_sd_dps", gyrocal::to_json(bias_sd_dps)},
                  {"K_sd", gyrocal::to_json(K_sd)},
                  {"accel_bias_sd_mps2", gyrocal::to_json(handheld.accel_bias_sd_mps2)},
                  {"accel_K_sd", gyrocal::to_json(handheld.accel_K_sd)},
                  {"g_sensitivity_sd_dps_per_mps2", gyrocal::to_json(handheld.g_sensitivity_sd)},
                  {"gravity_sd_before_mps2", handheld.gravity_sd_before_mps2},
                  {"gravity_sd_after_mps2", handheld.gravity_sd_after_mps2}};
  if (doc.contains("fit") && rate_range_dps.maxCoeff() > 0)
    doc["fit"]["rate_range_dps"] = gyrocal::to_json(rate_range_dps);
  if (accel_) {
    doc["accel"] = {{"bias_mps2", gyrocal::to_json(accel_->bias_mps2)}, {"K", gyrocal::to_json(accel_->K)}};
    if (accel_->has_g_sensitivity)
      doc["g_sensitivity_dps_per_mps2"] = gyrocal::to_json(accel_->g_sensitivity_dps_per_mps2);
  }
  return doc;
}

std::string LinearModel::summary() const {
  const bool hand = handheld.procedure.has_value();
  std::string s = accel_ && accel_->has_g_sensitivity
                      ? "linear model: output = b + K w + G f   (compensation w = K^-1 (output - b - G f))\n"
                  : hand ? "linear model: output = b + K w   (w: rate in the calibrated frame; w = K^-1 (output - b))\n"
                         : "linear model: output = b + K w   (w: table rate; compensation w = K^-1 (output - b))\n";
  const bool stats = plateaus > 0 || hand;
  s += "  b (deg/s):";
  for (int i = 0; i < 3; ++i)
    s += stats ? fmt::format("  {:+.5f} +- {:.5f}", bias_dps_[i], bias_sd_dps[i])
               : fmt::format("  {:+.5f}", bias_dps_[i]);
  s += "\n  K:\n";
  for (int r = 0; r < 3; ++r) {
    s += "   ";
    for (int c = 0; c < 3; ++c)
      s += stats ? fmt::format("  {:+.6f} +- {:.6f}", K_(r, c), K_sd(r, c)) : fmt::format("  {:+.6f}", K_(r, c));
    s += "\n";
  }
  if (plateaus > 0)
    s += fmt::format("  {} plateaus, residual RMS (deg/s) x {:.5f} y {:.5f} z {:.5f}, condition number {:.1f}\n",
                     plateaus, residual_rms_dps[0], residual_rms_dps[1], residual_rms_dps[2], condition_number);
  if (accel_) {
    s += "accelerometer: a = b_a + K_a f   (f: specific force in the calibrated frame; f = K_a^-1 (a - b_a))\n";
    s += "  b_a (m/s^2):";
    for (int i = 0; i < 3; ++i)
      s += hand ? fmt::format("  {:+.5f} +- {:.5f}", accel_->bias_mps2[i], handheld.accel_bias_sd_mps2[i])
                : fmt::format("  {:+.5f}", accel_->bias_mps2[i]);
    s += "\n  K_a:\n";
    for (int r = 0; r < 3; ++r) {
      s += "   ";
      for (int c = 0; c < 3; ++c)
        s += hand ? fmt::format("  {:+.6f} +- {:.6f}", accel_->K(r, c), handheld.accel_K_sd(r, c))
                  : fmt::format("  {:+.6f}", accel_->K(r, c));
      s += "\n";
    }
    if (accel_->has_g_sensitivity) {
      s += "  G (deg/s per m/s^2):\n";
      for (int r = 0; r < 3; ++r) {
        s += "   ";
        for (int c = 0; c < 3; ++c)
          s += fmt::format("  {:+.6f} +- {:.6f}", accel_->g_sensitivity_dps_per_mps2(r, c),
                           handheld.g_sensitivity_sd(r, c));
        s += "\n";
      }
    }
  }
  if (hand)
    s += fmt::format(
        "  {} procedure, {} poses; gravity magnitude SD over the poses {:.5f} m/s^2 raw, {:.5f} m/s^2 "
        "calibrated\n",
        to_string(*handheld.procedure), handheld.poses, handheld.gravity_sd_before_mps2,
        handheld.gravity_sd_after_mps2);
  return s;
}

std::unique_ptr<Model> LinearModel::read(const Json& doc, const std::string& source) {
  const JsonObject o(doc, source);
  const Eigen::Vector3d b = o.vector3("bias_dps");
  const Eigen::Matrix3d K = o.matrix3("K");
  require_invertible(K, source, "K");
  auto model = std::make_unique<LinearModel>(b, K);
  if (o.has("accel")) {
    const JsonObject a = o.object("accel");
    const Eigen::Matrix3d K_a = a.matrix3("K");
    require_invertible(K_a, source, "accel.K");
    model->set_accel(a.vector3("bias_mps2"), K_a);
    if (o.has("g_sensitivity_dps_per_mps2")) model->set_g_sensitivity(o.matrix3("g_sensitivity_dps_per_mps2"));
  } else if (o.has("g_sensitivity_dps_per_mps2")) {
    o.fail("accel", "an accelerometer part beside g_sensitivity_dps_per_mps2 (G acts on the specific force)");
  }
  if (o.has("fit")) model->rate_range_dps = o.object("fit").vector3_or("rate_range_dps", Eigen::Vector3d::Zero());
  if (model->rate_range_dps.minCoeff() < 0) o.fail("fit.rate_range_dps", "rates of 0 or more, deg/s");
  if (o.has("fit") && o.object("fit").has("procedure")) {
    const JsonObject f = o.object("fit");
    LinearModel::HandheldStats& h = model->handheld;
    h.procedure = find_procedure(f.string("procedure"));
    if (!h.procedure) f.fail("procedure", procedure_names());
    h.poses = f.count("poses", 1000000);
    model->bias_sd_dps = f.vector3("bias_sd_dps");
    model->K_sd = f.matrix3("K_sd");
    h.accel_bias_sd_mps2 = f.vector3_or("accel_bias_sd_mps2", Eigen::Vector3d::Zero());
    if (f.has("accel_K_sd")) h.accel_K_sd = f.matrix3("accel_K_sd");
    if (f.has("g_sensitivity_sd_dps_per_mps2")) h.g_sensitivity_sd = f.matrix3("g_sensitivity_sd_dps_per_mps2");
    h.gravity_sd_before_mps2 = f.number_or("gravity_sd_before_mps2", 0);
    h.gravity_sd_after_mps2 = f.number_or("gravity_sd_after_mps2", 0);
  } else if (o.has("fit")) {
    const JsonObject f = o.object("fit");
    model->plateaus = static_cast<std::size_t>(f.integer("plateaus"));
    model->condition_number = f.number("condition_number");
    model->residual_rms_dps = f.vector3("residual_rms_dps");
    model->bias_sd_dps = f.vector3("bias_sd_dps");
    model->K_sd = f.matrix3("K_sd");
  }
  return model;
}

LinearModel fit_linear(const PlateauTable& means) {
  const std::size_t n = means.rows.size();
  const std::string src = means.label();
  // Which table axes were rotated at all: K's column j needs rotation about axis j.
  std::string missing;
  const char* frames[] = {"outer (x)", "middle (y)", "inner (z)"};
  for (int j = 0; j < 3; ++j) {
    bool rotated = false;
    for (const Plateau& p : means.rows) rotated = rotated || std::abs(p.true_dps[j]) > 1e-9;
    if (!rotated) missing += std::string(missing.empty() ? "" : ", ") + frames[j];
  }
  if (!missing.empty())
    throw_at(src, 0,
             "cannot determine K: no plateau rotates the " + missing +
                 " frame; the linear model needs plateaus about all three frames");
  if (n < 5)
    throw_at(src, 0, fmt::format("cannot fit b and K (12 parameters) from {} plateaus: expected at least 5", n));

  Eigen::MatrixXd A(static_cast<long>(n), 4);
  Eigen::MatrixXd Y(static_cast<long>(n), 3);
  for (std::size_t r = 0; r < n; ++r) {
    const Plateau& p = means.rows[r];
    A.row(static_cast<long>(r)) << 1.0, p.true_dps[0], p.true_dps[1], p.true_dps[2];
    Y.row(static_cast<long>(r)) = p.raw_dps.transpose();
  }
  const LsqSolution lsq = least_squares(A, Y);
  const double condition = lsq.condition_number;
  if (!(condition < 1e10))
    throw_at(src, 0,
             fmt::format("cannot determine K: the design matrix is rank deficient (condition number {:.3g}); the "
                         "frames' rates are not independent",
                         condition));
  const Eigen::MatrixXd& X = lsq.x;  // 4 x 3: row 0 is b^T, rows 1-3 are K^T
  const Eigen::MatrixXd residual = Y - A * X;
  const double dof = static_cast<double>(n) - 4.0;
  // Covariance of each output's 4 parameters: sigma^2 (A^T A)^-1.
  const Eigen::MatrixXd& AtA_inv = lsq.unscaled_covariance;

  if (!X.allFinite())
    throw_at(src, 0, "the least-squares fit overflows: the plateau means hold values too large for a gyro");
  require_invertible(X.bottomRows(3).transpose(), src, "the fitted K");
  LinearModel model(X.row(0).transpose(), X.bottomRows(3).transpose());
  model.plateaus = n;
  for (const Plateau& p : means.rows) model.rate_range_dps = model.rate_range_dps.cwiseMax(p.true_dps.cwiseAbs());
  model.condition_number = condition;
  for (int i = 0; i < 3; ++i) {
    const double rss = residual.col(i).squaredNorm();
    model.residual_rms_dps[i] = std::sqrt(rss / static_cast<double>(n));
    const double sigma2 = rss / dof;
    model.bias_sd_dps[i] = std::sqrt(sigma2 * AtA_inv(0, 0));
    for (int j = 0; j < 3; ++j) model.K_sd(i, j) = std::sqrt(sigma2 * AtA_inv(j + 1, j + 1));
  }
  return model;
}

ModelType linear_model_type() {
  return plain_model_type<LinearModel>(
      LinearModel::kType, "bias + full 3x3 scale/misalignment matrix by least squares (12 parameters)", fit_linear);
}

}  // namespace gyrocal
