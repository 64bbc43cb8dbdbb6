#include "gyrocal/core/lm.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "gyrocal/core/error.hpp"

namespace gyrocal {

std::string to_string(LmStop stop) {
  switch (stop) {
    case LmStop::zero_residual:
      return "a zero residual";
    case LmStop::no_lower_cost:
      return "no step lowers the cost";
    case LmStop::cost_settled:
      return "the cost no longer falls";
    case LmStop::iteration_limit:
      return "the iteration limit";
  }
  return "?";
}

Eigen::MatrixXd numeric_jacobian(const Residuals& r, const Eigen::VectorXd& p, double relative_step) {
  Eigen::MatrixXd J;
  Eigen::VectorXd q = p;
  for (Eigen::Index j = 0; j < p.size(); ++j) {
    const double h = relative_step * std::max(std::abs(p[j]), 1.0);
    q[j] = p[j] + h;
    const Eigen::VectorXd plus = r(q);
    q[j] = p[j] - h;
    const Eigen::VectorXd minus = r(q);
    q[j] = p[j];
    if (J.size() == 0) J.resize(plus.size(), p.size());
    J.col(j) = (plus - minus) / (2 * h);
  }
  return J;
}

void LmOptions::validate() const {
  if (max_iterations < 1) throw Error("Levenberg-Marquardt: max_iterations must be 1 or more");
  if (!(relative_tolerance >= 0 && std::isfinite(relative_tolerance)) ||
      !(step_tolerance >= 0 && std::isfinite(step_tolerance)))
    throw Error("Levenberg-Marquardt: the tolerances must be finite and >= 0");
  if (!(initial_lambda > 0 && std::isfinite(initial_lambda)))
    throw Error("Levenberg-Marquardt: initial_lambda must be finite and > 0");
  if (!(difference_step > 0 && difference_step < 1))
    throw Error("Levenberg-Marquardt: difference_step must be between 0 and 1 (relative)");
}

LmResult levenberg_marquardt(const Residuals& r,
                             const Eigen::VectorXd& p0,
                             const LmOptions& options,
                             const Jacobian& jacobian) {
  options.validate();
  const auto jac = [&](const Eigen::VectorXd& p) {
    return jacobian ? jacobian(p) : numeric_jacobian(r, p, options.difference_step);
  };
  LmResult out;
  out.p = p0;
  out.residuals = r(p0);
  if (!out.residuals.allFinite()) throw Error("Levenberg-Marquardt: the residuals are not finite at the start");
  const Eigen::Index n = p0.size(), m = out.residuals.size();
  if (m < n) throw Error("Levenberg-Marquardt: fewer residuals than parameters");
  out.cost = out.initial_cost = out.residuals.squaredNorm();
  double lambda = options.initial_lambda;
  Eigen::MatrixXd J = jac(out.p);
  out.stop = LmStop::iteration_limit;
  for (out.iterations = 0; out.iterations < options.max_iterations; ++out.iterations) {
    if (out.cost == 0) {
      out.stop = LmStop::zero_residual;
      break;
    }
    // Marquardt's scaling: the damping of each parameter follows its column's norm.
    Eigen::VectorXd scale = J.colwise().norm().transpose();
    for (Eigen::Index j = 0; j < n; ++j)
      if (!(scale[j] > 0)) scale[j] = 1;
    bool improved = false;
    double new_cost = out.cost;
    Eigen::VectorXd step;
    for (int attempt = 0; attempt < 40 && !improved; ++attempt) {
      Eigen::MatrixXd A(m + n, n);
      A.topRows(m) = J;
      A.bottomRows(n) = (std::sqrt(lambda) * scale).asDiagonal();
      Eigen::VectorXd b = Eigen::VectorXd::Zero(m + n);
      b.head(m) = -out.residuals;
      step = A.colPivHouseholderQr().solve(b);
      const Eigen::VectorXd trial = out.p + step;
      const Eigen::VectorXd rt = r(trial);
      const double c = rt.allFinite() ? rt.squaredNorm() : std::numeric_limits<double>::infinity();
      if (c < out.cost) {
        improved = true;
        new_cost = c;
        out.p = trial;
        out.residuals = rt;
        lambda = std::max(lambda / 10, 1e-15);
      } else {
        lambda *= 10;
      }
    }
    if (!improved) {
      out.stop = LmStop::no_lower_cost;  // a minimum to working precision
      break;
    }
    const double drop = (out.cost - new_cost) / out.cost;
    out.cost = new_cost;
    J = jac(out.p);
    if (drop < options.relative_tolerance || step.norm() < options.step_tolerance * (out.p.norm() + 1e-300)) {
      out.stop = LmStop::cost_settled;
      ++out.iterations;
      break;
    }
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  out.condition_number = s[n - 1] > 0 ? s[0] / s[n - 1] : std::numeric_limits<double>::infinity();
  const double variance = m > n ? out.cost / static_cast<double>(m - n) : 0;
  Eigen::VectorXd inv_s2(n);
  for (Eigen::Index k = 0; k < n; ++k)
    inv_s2[k] = s[k] > 0 ? 1 / (s[k] * s[k]) : std::numeric_limits<double>::infinity();
  out.covariance = svd.matrixV() * inv_s2.asDiagonal() * svd.matrixV().transpose() * variance;
  out.standard_error = out.covariance.diagonal().cwiseMax(0).cwiseSqrt();
  return out;
}

}  // namespace gyrocal
