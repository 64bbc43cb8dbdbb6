// Linear least squares: minimise |A X - Y| over X, for one or several right-hand sides, by an
// orthogonal factorisation of A and never by the normal equations A^T A X = A^T Y (which square
// the condition number; DESIGN §5). Every solution reports the numerical rank of A and its
// condition number, so that a caller can refuse a design its data do not constrain.
#pragma once

#include <Eigen/Core>

namespace gyrocal {

enum class LsqMethod {
  svd,  // Jacobi SVD: exact singular values, hence the condition number and (A^T A)^-1
  qr,   // column-pivoted Householder QR: cheaper; condition estimated from |R_11| / |R_rr|
};

struct LsqSolution {
  Eigen::MatrixXd x;                    // cols(A) x cols(Y)
  Eigen::Index rank = 0;                // singular values (svd) or |R_kk| (qr) above tolerance times the largest
  double condition_number = 0;          // largest over smallest singular value; infinite when one is 0
  Eigen::VectorXd singular_values;      // svd only, descending
  Eigen::MatrixXd unscaled_covariance;  // svd only: (A^T A)^-1 = V S^-2 V^T, for parameter errors
  bool full_rank() const { return rank == x.rows(); }
};

// rank_tolerance is relative to the largest singular value (|R_11| for qr); a negative one takes
// the factorisation's own default (machine epsilon times the size of A). A with fewer rows than
// columns reports rank < cols.
LsqSolution least_squares(const Eigen::MatrixXd& A,
                          const Eigen::MatrixXd& Y,
                          LsqMethod method = LsqMethod::svd,
                          double rank_tolerance = 1e-10);

}  // namespace gyrocal
