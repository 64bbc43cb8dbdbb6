// The linear model with separate scale factors for positive and negative rates (IEEE Std 952's
// scale-factor asymmetry; 15 parameters):
//
//   linear-asym  output_i = b_i + s+_i max(w_i, 0) + s-_i min(w_i, 0) + sum_{j != i} K_ij w_j
//
// Fitted per output axis by least squares through the SVD of its design matrix; compensates by
// inverting the model with a sign-consistent iteration.
#pragma once

#include "gyrocal/models/model.hpp"
#include "gyrocal/runtime/runtime.hpp"

namespace gyrocal {

class AsymmetricLinearModel final : public Model {
 public:
  AsymmetricLinearModel(const Eigen::Vector3d& bias_dps,
                        const Eigen::Matrix3d& K,
                        const Eigen::Vector3d& scale_pos,
                        const Eigen::Vector3d& scale_neg);
  static constexpr const char* kType = "linear-asym";  // its name in files and flags
  std::string type() const override { return kType; }
  // By the runtime's kernel (runtime::f64::asym), the code every exported header carries.
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  std::size_t parameter_count() const override { return 15; }
  Json to_json() const override;
  std::string summary() const override;
  // The forward model: raw output for a table rate.
  Eigen::Vector3d output_dps(const Eigen::Vector3d& rate_dps) const;
  const Eigen::Vector3d& bias_dps() const { return bias_dps_; }
  // The cross-axis terms, with the mean of the two scale factors on the diagonal.
  const Eigen::Matrix3d& K() const { return K_; }
  const Eigen::Vector3d& scale_pos() const { return scale_pos_; }
  const Eigen::Vector3d& scale_neg() const { return scale_neg_; }
  Eigen::Vector3d residual_rms_dps = Eigen::Vector3d::Zero();
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  Eigen::Vector3d bias_dps_;
  Eigen::Matrix3d K_;  // off-diagonal cross-axis terms; the diagonal is unused
  Eigen::Vector3d scale_pos_, scale_neg_;
  runtime::f64::asym_model kernel_{};  // b, and the inverses minus I of the mean and of each octant
};

AsymmetricLinearModel fit_linear_asym(const PlateauTable& means);
ModelType linear_asym_model_type();

}  // namespace gyrocal
