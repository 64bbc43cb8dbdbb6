// The traditional model of the source paper: output = b + K w.
//
// b is the bias vector (deg/s) and K the full 3x3 scale-factor and misalignment matrix (rows:
// gyro x, y, z output; columns: table x, y, z = outer, middle, inner rate; diagonal: scale
// factors; off-diagonal: cross-axis terms from mounting and internal misalignment). Both are
// fitted by least squares over the plateau means of all frames, through the SVD of the design
// matrix [1 w^T] (no normal equations). Compensation inverts it: w = K^-1 (output - b).
//
// The fit reports the residual RMS per axis, the condition number of the design, and standard
// errors of b and K from the residual variance; it refuses a design that cannot determine K,
// such as plateaus about one frame only.
//
// Fitted to a hand-held session (models/handheld.hpp), the model also carries an accelerometer
// part in the same convention, a = b_a + K_a f, and optionally the gyro's g-sensitivity G:
// output = b + K w + G f, w and f in the calibrated frame.
#pragma once

#include <optional>

#include "gyrocal/models/model.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/runtime/runtime.hpp"

namespace gyrocal {

class LinearModel final : public Model {
 public:
  LinearModel(const Eigen::Vector3d& bias_dps, const Eigen::Matrix3d& K);

  static constexpr const char* kType = "linear";  // its name in files and flags
  std::string type() const override { return kType; }
  // By the runtime's kernel (runtime::f64::linear), the code every exported header carries.
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override {
    Eigen::Vector3d w;
    runtime::f64::linear(&kernel_, raw_dps.data(), w.data());
    return w;
  }
  using Model::rate_dps_batch;
  void rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned threads) const override;
  void rate_dps_rows(const double* in, double* out, std::size_t n, unsigned threads) const override;
  std::size_t parameter_count() const override {
    return 12 + (accel_ ? 12 : 0) + (accel_ && accel_->has_g_sensitivity ? 9 : 0);
  }
  Json to_json() const override;
  std::string summary() const override;

  const Eigen::Vector3d& bias_dps() const { return bias_dps_; }
  const Eigen::Matrix3d& K() const { return K_; }
  const Eigen::Matrix3d& K_inv() const { return K_inv_; }
  const AccelCorrection* accel_correction() const override { return accel_ ? &*accel_ : nullptr; }
  // Adds the accelerometer part (K_a checked for inversion) and, when given, G.
  void set_accel(const Eigen::Vector3d& bias_mps2, const Eigen::Matrix3d& K_a);
  void set_g_sensitivity(const Eigen::Matrix3d& G_dps_per_mps2);

  // Statistics of a hand-held fit (no procedure when the model was not fitted to one).
  struct HandheldStats {
    std::optional<ProcedureKind> procedure;
    std::size_t poses = 0;
    Eigen::Vector3d accel_bias_sd_mps2 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d accel_K_sd = Eigen::Matrix3d::Zero();
    Eigen::Matrix3d g_sensitivity_sd = Eigen::Matrix3d::Zero();
    double gravity_sd_before_mps2 = 0, gravity_sd_after_mps2 = 0;
  } handheld;

  // Fit statistics (zero when the model was not fitted here).
  // The largest rate about each calibrated axis in the data the model was fitted to, deg/s.
  Eigen::Vector3d rate_range_dps = Eigen::Vector3d::Zero();
  std::size_t plateaus = 0;
  double condition_number = 0;
  Eigen::Vector3d residual_rms_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_sd_dps = Eigen::Vector3d::Zero();
  Eigen::Matrix3d K_sd = Eigen::Matrix3d::Zero();

  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  Eigen::Vector3d bias_dps_;
  Eigen::Matrix3d K_;
  Eigen::Matrix3d K_inv_;
  runtime::f64::linear_model kernel_{};  // b and K^-1 - I
  std::optional<AccelCorrection> accel_;
};

// Least-squares b and K; throws Error when the plateaus cannot determine them.
LinearModel fit_linear(const PlateauTable& means);

ModelType linear_model_type();

}  // namespace gyrocal
