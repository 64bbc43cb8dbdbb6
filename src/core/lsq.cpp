#include "gyrocal/core/lsq.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

namespace gyrocal {

LsqSolution least_squares(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Y, LsqMethod method, double rank_tolerance) {
  LsqSolution out;
  const Eigen::Index n = A.cols();
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (method == LsqMethod::svd) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
    out.singular_values = svd.singularValues();
    const Eigen::VectorXd& s = out.singular_values;
    const Eigen::Index k = s.size();
    out.condition_number = k > 0 && s[k - 1] > 0 ? s[0] / s[k - 1] : inf;
    for (Eigen::Index i = 0; i < k; ++i)
      if (s[i] > rank_tolerance * s[0]) ++out.rank;
    if (Y.cols() == 1)
      out.x = Eigen::VectorXd(svd.solve(Eigen::VectorXd(Y.col(0))));
    else
      out.x = svd.solve(Y);
    if (k == n) {
      const Eigen::MatrixXd V = svd.matrixV();
      out.unscaled_covariance = V * s.cwiseInverse().cwiseAbs2().asDiagonal() * V.transpose();
    }
  } else {
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
    if (rank_tolerance >= 0) qr.setThreshold(rank_tolerance);
    out.rank = qr.rank();
    const Eigen::Index k = std::min(A.rows(), n);
    const double first = k > 0 ? std::abs(qr.matrixQR()(0, 0)) : 0.0;
    const double last = k > 0 ? std::abs(qr.matrixQR()(k - 1, k - 1)) : 0.0;
    out.condition_number = last > 0 ? first / last : inf;
    // One right-hand side through the vector kernels, as a vector solve would be written.
    if (Y.cols() == 1)
      out.x = Eigen::VectorXd(qr.solve(Eigen::VectorXd(Y.col(0))));
    else
      out.x = qr.solve(Y);
  }
  if (A.rows() < n) out.rank = std::min(out.rank, A.rows());
  return out;
}

}  // namespace gyrocal
