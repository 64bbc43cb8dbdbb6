// The linear model with odd polynomial terms of the rate about each axis (W the largest
// calibration rate; 12 + 3 (degree - 1) / 2 parameters):
//
//   poly  output_i = b_i + sum_j K_ij w_j + sum_{k = 3, 5, .., degree} c_ik (w_i / W)^k
//
// Fitted per output axis by least squares through the SVD of its design matrix; compensates by
// Newton's method from the linear inverse, in the runtime's kernel (runtime::f64::poly). A raw
// output where Newton's method does not converge (beyond a turning point of the polynomial, far
// outside the calibrated range) is the kernel's flag kOutOfRange, and NaN here, which compensate
// and validate refuse.
#pragma once

#include <memory>

#include "gyrocal/models/model.hpp"

namespace gyrocal {

class PolynomialModel final : public Model {
 public:
  // coefficients_dps(i, m): the term c_i,(2m+3) of axis i, deg/s.
  PolynomialModel(const Eigen::Vector3d& bias_dps,
                  const Eigen::Matrix3d& K,
                  double rate_scale_dps,
                  const Eigen::MatrixXd& coefficients_dps);
  static constexpr const char* kType = "poly";  // its name in files and flags
  std::string type() const override { return kType; }
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  std::size_t parameter_count() const override { return 12 + static_cast<std::size_t>(coefficients_.size()); }
  Json to_json() const override;
  std::string summary() const override;
  Eigen::Vector3d output_dps(const Eigen::Vector3d& rate_dps) const;
  const Eigen::Vector3d& bias_dps() const { return bias_dps_; }
  const Eigen::Matrix3d& K() const { return K_; }
  const Eigen::Matrix3d& K_inv() const { return K_inv_; }
  double rate_scale_dps() const { return rate_scale_dps_; }
  const Eigen::MatrixXd& coefficients_dps() const { return coefficients_; }
  int degree() const { return 1 + 2 * static_cast<int>(coefficients_.cols()); }
  Eigen::Vector3d residual_rms_dps = Eigen::Vector3d::Zero();
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  Eigen::Vector3d bias_dps_;
  Eigen::Matrix3d K_, K_inv_;
  double rate_scale_dps_;
  Eigen::MatrixXd coefficients_;  // 3 x (degree - 1) / 2
  struct Kernel;                  // the runtime's poly structure and the coefficients it points to, shared by copies
  std::shared_ptr<const Kernel> kernel_;
};

PolynomialModel fit_poly(const PlateauTable& means, int degree = 3);
ModelType poly_model_type();

}  // namespace gyrocal
