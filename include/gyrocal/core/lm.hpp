// Levenberg-Marquardt: minimise |r(p)|^2 over the parameters p of a nonlinear residual vector.
//
// Each step solves (J^T J + lambda diag(J^T J)) dp = -J^T r (Marquardt's scaling, so that the
// parameters' units do not matter) through the QR factorisation of the augmented Jacobian, never
// the normal equations; lambda shrinks after a step that lowers the cost and grows after one that
// does not. The Jacobian is the caller's, or central differences of r. At the solution the
// result carries the standard error of every parameter, sqrt(diag((J^T J)^-1) * rss / (m - n)),
// and the condition number of J, so that a caller can refuse or flag parameters the data do not
// determine.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>

namespace gyrocal {

using Residuals = std::function<Eigen::VectorXd(const Eigen::VectorXd& p)>;
using Jacobian = std::function<Eigen::MatrixXd(const Eigen::VectorXd& p)>;

struct LmOptions {
  int max_iterations = 200;
  double relative_tolerance = 1e-12;  // stop when the cost falls by less than this fraction
  double step_tolerance = 1e-12;      // or the step is this small relative to |p|
  double initial_lambda = 1e-3;
  // Central-difference step of parameter j: max(|p_j|, 1) * this, when no Jacobian is given.
  double difference_step = 1e-6;
  void validate() const;  // an Error naming the first setting out of range
};

// Why the iteration stopped: the first three are convergence, the last is not.
enum class LmStop { zero_residual, no_lower_cost, cost_settled, iteration_limit };
std::string to_string(LmStop stop);

struct LmResult {
  Eigen::VectorXd p;
  Eigen::VectorXd residuals;
  Eigen::VectorXd standard_error;  // per parameter, from J at p and the residual variance
  Eigen::MatrixXd covariance;      // (J^T J)^-1 rss / (m - n): the parameters' covariance
  double cost = 0;                 // |r|^2 at p
  double initial_cost = 0;
  double condition_number = 0;  // of J at p (largest over smallest singular value)
  int iterations = 0;
  LmStop stop = LmStop::iteration_limit;
  bool converged() const { return stop != LmStop::iteration_limit; }
};

// Central differences of r at p.
Eigen::MatrixXd numeric_jacobian(const Residuals& r, const Eigen::VectorXd& p, double relative_step = 1e-6);

LmResult levenberg_marquardt(const Residuals& r,
                             const Eigen::VectorXd& p0,
                             const LmOptions& options = {},
                             const Jacobian& jacobian = nullptr);

}  // namespace gyrocal
