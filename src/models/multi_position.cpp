// The multi-position hand-held fit (Session::multi_position): the accelerometer from the
// magnitude of gravity over the poses, then the gyro from the rotations between them.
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

// ---- multi-position

void Session::check_pose_count() {
  const std::size_t n = rests.size();
  std::string found;
  for (const StaticInterval& r : rests)
    found += fmt::format("{}{:.1f} to {:.1f} s", found.empty() ? "" : ", ", r.start_s, r.end_s);
  if (n < 4)
    throw_at(log.source, 0,
             fmt::format("{} static intervals found ({}): a multi-position calibration needs an initial rest and "
                         "9 poses at the least ({} recommended); adjust the detector (--static-threshold, "
                         "--min-static-s) or annotate the session (--parts)",
                         n, found.empty() ? "none" : found, kRecommendedPoses));
  const StaticInterval& rest0 = rests.front();
  fit.initial_rest_s = rest0.end_s - rest0.start_s;
  if (fit.initial_rest_s < kRecommendedInitialRestS)
    warn(fmt::format("the initial rest lasts {:.1f} s; {:g} s or more is recommended for the gyro bias",
                     fit.initial_rest_s, kRecommendedInitialRestS));
  if (n - 1 < kRecommendedPoses)
    warn(
        fmt::format("{} poses after the initial rest; {} or more are recommended (36 better): the parameters are "
                    "less certain, see their standard errors",
                    n - 1, kRecommendedPoses));
  if (n < 10)
    throw_at(log.source, 0,
             fmt::format("{} rests found with the initial rest ({}): the accelerometer's 9 parameters need 10 at the "
                         "least",
                         n, found));
  for (std::size_t k = 0; k < n; ++k) fit.poses.push_back({names[k], rests[k]});
  check_directions();
}

// Stage 1: the accelerometer, from the gravity magnitude of every pose.
LmResult Session::fit_accel_magnitudes() {
  const std::size_t n = rests.size();
  const double g0 = o.gravity_mps2;
  std::vector<double> mags;
  for (const StaticInterval& r : rests) mags.push_back(r.accel_mean_mps2.norm());
  std::nth_element(mags.begin(), mags.begin() + static_cast<long>(n / 2), mags.end());
  Eigen::VectorXd p0(9);
  const double s0 = mags[n / 2] / g0;
  p0 << 0, 0, 0, s0, 0, s0, 0, 0, s0;
  const Residuals accel_r = [&](const Eigen::VectorXd& p) {
    const Eigen::Vector3d b = p.head<3>();
    const Eigen::Matrix3d Li = lower_from(p, 3).inverse();
    Eigen::VectorXd r(static_cast<Eigen::Index>(n));
    for (std::size_t k = 0; k < n; ++k)
      r[static_cast<Eigen::Index>(k)] = (Li * (rests[k].accel_mean_mps2 - b)).norm() - g0;
    return r;
  };
  const LmResult a = levenberg_marquardt(accel_r, p0);
  fit.accel_iterations = a.iterations;
  const Eigen::Matrix3d L = lower_from(a.p, 3);
  const HandheldLimits& limits = o.limits;
  if (!(L.diagonal().minCoeff() > limits.min_accel_scale && L.diagonal().maxCoeff() < limits.max_accel_scale) ||
      !a.p.allFinite())
    throw_at(log.source, 0,
             fmt::format("the accelerometer fit did not converge to a plausible sensor (scale factors outside {:g} to "
                         "{:g}): check the units of ax,ay,az (m/s^2) and that the poses are static",
                         limits.min_accel_scale, limits.max_accel_scale));
  require_converged(a, "accelerometer");
  fit.model.set_accel(a.p.head<3>(), L);
  fit.model.handheld.accel_bias_sd_mps2 = a.standard_error.head<3>();
  fit.model.handheld.accel_K_sd = lower_from(a.standard_error, 3);
  return a;
}

// The motions from the end of one pose to the start of the next, those that saturate left out.
std::vector<Session::Motion> Session::collect_motions(const Eigen::Vector3d& b, const Eigen::Matrix3d* G) {
  std::vector<Motion> motions;
  for (std::size_t k = 1; k < rests.size(); ++k) {
    Motion m{rests[k - 1].last, rests[k].first, k - 1, k, {}};
    if (const int axis = saturated_axis(m.first, m.last); axis >= 0) {
      warn(
          fmt::format("the motion into {} ({:.1f} to {:.1f} s) saturates the gyro (|g{}| reaches {:g} deg/s): left "
                      "out of the gyro fit; turn more slowly",
                      names[k], log.t_s()[m.first], log.t_s()[m.last], axis_letter(axis), o.full_scale_dps));
      continue;
    }
    for (std::size_t r = m.first; r < m.last; ++r) m.rates.push_back(unbiased(r, b, G));
    motions.push_back(std::move(m));
  }
  if (motions.size() < 4)
    throw_at(log.source, 0,
             fmt::format("{} motions between poses are usable: the gyro's 9 parameters need 4 at the least",
                         motions.size()));
  fit.motions_used = motions.size();
  return motions;
}

// Stage 2: the gyro's K, from the gravity direction carried from pose to pose.
void Session::fit_gyro_directions(const std::vector<Motion>& motions,
                                  const LmResult& a,
                                  const Eigen::Vector3d& b,
                                  const Eigen::Matrix3d* G) {
  const std::vector<double>& t = log.t_s();
  const auto directions = [&](const Eigen::Vector3d& ba, const Eigen::Matrix3d& Ka) {
    std::vector<Eigen::Vector3d> u;
    const Eigen::Matrix3d Ki = Ka.inverse();
    for (const StaticInterval& r : rests) u.push_back((Ki * (r.accel_mean_mps2 - ba)).normalized());
    return u;
  };
  const auto predict = [&](const Motion& m, const Eigen::Matrix3d& M, const Eigen::Vector3d& from) {
    const Eigen::Quaterniond q =
        integrate_rates([&](std::size_t r) -> Eigen::Vector3d { return M * m.rates[r - m.first]; }, t, m.first, m.last);
    return Eigen::Vector3d(q.conjugate() * from);  // the first pose's vertical, seen from the second
  };
  const auto to_matrix = [](const Eigen::VectorXd& p) {
    return Eigen::Matrix3d(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(p.data()));
  };
  const auto fit_gyro = [&](const std::vector<Eigen::Vector3d>& u, const Eigen::VectorXd& start) {
    const Residuals gyro_r = [&](const Eigen::VectorXd& p) {
      const Eigen::Matrix3d M = to_matrix(p);
      Eigen::VectorXd r(static_cast<Eigen::Index>(3 * motions.size()));
      for (std::size_t k = 0; k < motions.size(); ++k)
        r.segment<3>(static_cast<Eigen::Index>(3 * k)) =
            predict(motions[k], M, u[motions[k].from_pose]) - u[motions[k].to_pose];
      return r;
    };
    return levenberg_marquardt(gyro_r, start);
  };
  const AccelCorrection accel = *fit.model.accel_correction();
  const std::vector<Eigen::Vector3d> u = directions(accel.bias_mps2, accel.K);
  Eigen::VectorXd m0(9);
  m0 << 1, 0, 0, 0, 1, 0, 0, 0, 1;
  const LmResult gr = fit_gyro(u, m0);
  fit.gyro_iterations = gr.iterations;
  require_converged(gr, "gyro");
  const Eigen::Matrix3d M = to_matrix(gr.p);
  const Eigen::Matrix3d K = M.inverse();
  require_invertible(K, log.source, "the fitted K");
  // K's covariance: the gyro stage's own, plus the accelerometer's uncertainty carried through
  // the gravity directions (the gyro stage refitted at +-1 sigma along each principal axis of the
  // accelerometer's covariance: linear propagation).
  Eigen::MatrixXd cov_M = gr.covariance;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(a.covariance);
  int unconverged = 0;
  for (Eigen::Index j = 0; j < eig.eigenvalues().size(); ++j) {
    const double lambda = eig.eigenvalues()[j];
    if (!(lambda > 0) || !std::isfinite(lambda)) continue;
    const Eigen::VectorXd step = std::sqrt(lambda) * eig.eigenvectors().col(j);
    Eigen::VectorXd dm = Eigen::VectorXd::Zero(9);
    for (double sign : {1.0, -1.0}) {
      const Eigen::VectorXd pa = a.p + sign * step;
      const LmResult g2 = fit_gyro(directions(pa.head<3>(), lower_from(pa, 3)), gr.p);
      unconverged += g2.converged() ? 0 : 1;
      dm += sign * 0.5 * (g2.p - gr.p);
    }
    cov_M += dm * dm.transpose();
  }
  if (unconverged > 0)
    warn(
        fmt::format("{} of the gyro refits that carry the accelerometer's uncertainty into K did not converge: K's "
                    "standard errors may be too small",
                    unconverged));
  set_gyro(b, K, inverse_sd(K, cov_M), G);
  double ss = 0;
  for (const Motion& m : motions) {
    const Eigen::Vector3d v = predict(m, M, u[m.from_pose]).normalized();
    const double e = std::acos(std::clamp(v.dot(u[m.to_pose]), -1.0, 1.0)) / kDegToRad;
    fit.poses[m.to_pose].direction_error_deg = e;
    ss += e * e;
  }
  fit.gyro_direction_rms_deg = std::sqrt(ss / static_cast<double>(motions.size()));
  if (gr.condition_number > o.limits.gyro_fit_warn_condition)
    warn(
        fmt::format("the motions between the poses determine the gyro's K poorly (condition number {:.3g}): turn "
                    "about every axis between poses",
                    gr.condition_number));
}

void Session::multi_position() {
  check_pose_count();
  const LmResult a = fit_accel_magnitudes();
  Eigen::Vector3d b = rests.front().gyro_mean_dps;
  Eigen::Matrix3d G;
  const Eigen::Matrix3d* Gp = fit_bias(b, G, fit.initial_rest_s);
  fit_gyro_directions(collect_motions(b, Gp), a, b, Gp);
}

}  // namespace gyrocal::internal
