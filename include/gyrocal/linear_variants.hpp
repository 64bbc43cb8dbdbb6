// Two extensions of the linear model that fit the scale-factor errors a line cannot:
//
//   linear-asym  output_i = b_i + s+_i max(w_i, 0) + s-_i min(w_i, 0) + sum_{j != i} K_ij w_j
//                (separate scale factors for positive and negative rates, IEEE Std 952's
//                scale-factor asymmetry; 15 parameters)
//   poly         output_i = b_i + sum_j K_ij w_j + sum_{k = 3, 5, .., degree} c_ik (w_i / W)^k
//                (odd polynomial terms of the rate about each axis, W the largest calibration rate;
//                12 + 3 (degree - 1) / 2 parameters)
//
// Both are fitted per output axis by least squares through the SVD of their design matrix, and
// compensate by inverting the model: sign-consistent iteration for linear-asym, Newton's method
// from the linear inverse for poly.
#pragma once

#include "gyrocal/model.hpp"

namespace gyrocal {

class AsymmetricLinearModel final : public Model {
 public:
  AsymmetricLinearModel(const Eigen::Vector3d& bias_dps, const Eigen::Matrix3d& K, const Eigen::Vector3d& scale_pos,
                        const Eigen::Vector3d& scale_neg);
  std::string type() const override { return "linear-asym"; }
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  std::size_t parameter_count() const override { return 15; }
  Json to_json() const override;
  std::string summary() const override;
  // The forward model: raw output for a table rate.
  Eigen::Vector3d output_dps(const Eigen::Vector3d& rate_dps) const;
  const Eigen::Vector3d& scale_pos() const { return scale_pos_; }
  const Eigen::Vector3d& scale_neg() const { return scale_neg_; }
  Eigen::Vector3d residual_rms_dps = Eigen::Vector3d::Zero();
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  Eigen::Vector3d bias_dps_;
  Eigen::Matrix3d K_;  // off-diagonal cross-axis terms; the diagonal is unused
  Eigen::Vector3d scale_pos_, scale_neg_;
};

class PolynomialModel final : public Model {
 public:
  // coefficients_dps(i, m): the term c_i,(2m+3) of axis i, deg/s.
  PolynomialModel(const Eigen::Vector3d& bias_dps, const Eigen::Matrix3d& K, double rate_scale_dps,
                  const Eigen::MatrixXd& coefficients_dps);
  std::string type() const override { return "poly"; }
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  std::size_t parameter_count() const override { return 12 + static_cast<std::size_t>(coefficients_.size()); }
  Json to_json() const override;
  std::string summary() const override;
  Eigen::Vector3d output_dps(const Eigen::Vector3d& rate_dps) const;
  int degree() const { return 1 + 2 * static_cast<int>(coefficients_.cols()); }
  Eigen::Vector3d residual_rms_dps = Eigen::Vector3d::Zero();
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  Eigen::Vector3d bias_dps_;
  Eigen::Matrix3d K_, K_inv_;
  double rate_scale_dps_;
  Eigen::MatrixXd coefficients_;  // 3 x (degree - 1) / 2
};

AsymmetricLinearModel fit_linear_asym(const PlateauTable& means);
PolynomialModel fit_poly(const PlateauTable& means, int degree = 3);

ModelType linear_asym_model_type();
ModelType poly_model_type();

}  // namespace gyrocal
