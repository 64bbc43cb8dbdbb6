// Pieces shared by the model fits: the least-squares solve that refuses an unconstrained design,
// and the check that every axis was turned both ways.
#pragma once

#include <Eigen/Core>
#include <fmt/format.h>
#include <string>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal::internal {

// Least squares of y on the columns of A through the SVD, refusing a rank-deficient design
// (a singular value below 1e-10 of the largest) with a message naming what it could not find.
inline Eigen::VectorXd solve_constrained(const Eigen::MatrixXd& A,
                                         const Eigen::VectorXd& y,
                                         const std::string& source,
                                         const std::string& what) {
  const LsqSolution s = least_squares(A, y, LsqMethod::svd, 1e-10);
  if (!s.full_rank()) throw_at(source, 0, "cannot determine the " + what + ": the plateaus do not constrain it");
  return s.x.col(0);
}

// Throws unless every axis has a plateau turning it forwards and one turning it backwards.
inline void require_both_signs(const PlateauTable& means, const std::string& model) {
  for (int i = 0; i < kAxes; ++i) {
    bool pos = false, neg = false;
    for (const Plateau& p : means.rows) pos = pos || p.true_dps[i] > 1e-9, neg = neg || p.true_dps[i] < -1e-9;
    if (!pos || !neg)
      throw_at(means.label(), 0,
               fmt::format("cannot fit the {} model: no plateau rotates the {} axis {}", model, axis_letter(i),
                           pos ? "backwards" : (neg ? "forwards" : "at all")));
  }
}

}  // namespace gyrocal::internal
