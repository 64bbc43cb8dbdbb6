// The hand-held fit's shared steps: the bias (and g-sensitivity), the convergence check, and the
// helpers of handheld_session_internal.hpp.
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <map>

#include "gyrocal/core/random.hpp"
#include "gyrocal/core/rotation.hpp"

#include "handheld_session_internal.hpp"

namespace gyrocal::internal {

// Lower-triangular K_a from its 6 free entries (row by row) and back.
Eigen::Matrix3d lower_from(const Eigen::VectorXd& p, Eigen::Index at) {
  Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
  L(0, 0) = p[at];
  L(1, 0) = p[at + 1];
  L(1, 1) = p[at + 2];
  L(2, 0) = p[at + 3];
  L(2, 1) = p[at + 4];
  L(2, 2) = p[at + 5];
  return L;
}

double sd_of(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

// The standard errors of K = M^-1 from the covariance of vec(M) (M row by row): dK = -K dM K.
Eigen::Matrix3d inverse_sd(const Eigen::Matrix3d& K, const Eigen::MatrixXd& cov_M) {
  Eigen::Matrix3d sd;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      Eigen::VectorXd d(9);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) d[3 * a + b] = -K(i, a) * K(b, j);
      sd(i, j) = std::sqrt(std::max(0.0, d.dot(cov_M * d)));
    }
  return sd;
}

const Eigen::Matrix3d* Session::fit_bias(Eigen::Vector3d& b, Eigen::Matrix3d& G, double seconds) {
  for (int i = 0; i < 3; ++i) fit.model.bias_sd_dps[i] = noise_density(i) / std::sqrt(seconds > 0 ? seconds : 1);
  G.setZero();
  if (!o.g_sensitivity) return nullptr;
  fit_g_sensitivity(b, G);
  return &G;
}

void Session::require_converged(const LmResult& r, const char* stage) const {
  if (!r.converged())
    throw_at(log.source, 0,
             fmt::format("the {} fit did not converge ({} after {} iterations): the session does not determine it; "
                         "check that the poses are static and far apart, and the units of the log",
                         stage, to_string(r.stop), r.iterations));
}
}  // namespace gyrocal::internal
