// The hand-held fit's working state (Session) and the helpers its steps share; the steps are in
// multi_position.cpp and ferraris.cpp, the entry point in handheld.cpp. Private to models/.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/lm.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/plan/procedure.hpp"

namespace gyrocal::internal {

inline constexpr const char* kAccelNames[] = {"ax", "ay", "az"};

// Lower-triangular K_a from its 6 free entries (row by row).
Eigen::Matrix3d lower_from(const Eigen::VectorXd& p, Eigen::Index at);
// The sample standard deviation (n - 1); 0 for fewer than two values.
double sd_of(const std::vector<double>& v);
// The standard errors of K = M^-1 from the covariance of vec(M) (M row by row): dK = -K dM K.
Eigen::Matrix3d inverse_sd(const Eigen::Matrix3d& K, const Eigen::MatrixXd& cov_M);

struct Session {
  const RateLog& log;
  const HandheldFitOptions& o;
  HandheldFit& fit;
  std::vector<StaticInterval> rests;  // in row order
  std::vector<std::string> names;     // one per rest

  // Calibrated specific force of a raw accelerometer vector.
  Eigen::Vector3d force(const Eigen::Vector3d& a) const {
    const AccelCorrection* c = fit.model.accel_correction();
    return c ? c->specific_force_mps2(a) : a;
  }
  Eigen::Vector3d accel_row(std::size_t r) const {
    return {log.column(kAccelNames[0])[r], log.column(kAccelNames[1])[r], log.column(kAccelNames[2])[r]};
  }
  Eigen::Vector3d gyro_row(std::size_t r) const { return {log.raw_dps(0)[r], log.raw_dps(1)[r], log.raw_dps(2)[r]}; }
  // The raw gyro at row r with the bias and, when fitted, the g-sensitivity removed.
  Eigen::Vector3d unbiased(std::size_t r, const Eigen::Vector3d& b, const Eigen::Matrix3d* G) const {
    Eigen::Vector3d g = gyro_row(r) - b;
    if (G) g -= *G * force(accel_row(r));
    return g;
  }
  double noise_density(int axis) const {
    return std::sqrt(fit.detection.gyro_noise_var_dps2[axis] / fit.detection.sample_rate_hz);
  }

  void warn(std::string w) { fit.warnings.push_back(std::move(w)); }

  // The first gyro axis with a sample at or beyond full scale in rows [first, last], or -1.
  int saturated_axis(std::size_t first, std::size_t last) const {
    for (int i = 0; i < 3; ++i)
      for (std::size_t r = first; r <= last; ++r)
        if (std::abs(log.raw_dps(i)[r]) >= o.full_scale_dps) return i;
    return -1;
  }

  // Warns about axes that no pose points up or down (within 60 deg).
  void check_directions() {
    for (int i = 0; i < 3; ++i)
      for (int sign : {1, -1}) {
        bool seen = false;
        for (const StaticInterval& r : rests) {
          const Eigen::Vector3d u = r.accel_mean_mps2.normalized();
          seen = seen || sign * u[i] > o.limits.up_cosine;
        }
        if (!seen)
          warn(
              fmt::format("no pose has {}{} pointing up (within 60 deg): the poses do not span all directions, "
                          "so the {} bias and scale of the accelerometer separate poorly (see their standard errors)",
                          sign > 0 ? '+' : '-', axis_letter(i), axis_letter(i)));
      }
  }

  // The gyro's b and G by least squares over the rests: mean_k = b + G f_k.
  void fit_g_sensitivity(Eigen::Vector3d& b, Eigen::Matrix3d& G) {
    const Eigen::Index n = static_cast<Eigen::Index>(rests.size());
    if (n < 5) throw_at(log.source, 0, fmt::format("the g-sensitivity needs 5 poses or more, the session has {}", n));
    Eigen::MatrixXd A(n, 4), Y(n, 3);
    for (Eigen::Index k = 0; k < n; ++k) {
      const StaticInterval& r = rests[static_cast<std::size_t>(k)];
      A.row(k) << 1.0, force(r.accel_mean_mps2).transpose();
      Y.row(k) = r.gyro_mean_dps.transpose();
    }
    const LsqSolution s = least_squares(A, Y);
    if (!s.full_rank() || !(s.condition_number < o.limits.g_fit_max_condition))
      throw_at(log.source, 0, "the poses do not determine the g-sensitivity: they point too few directions up");
    b = s.x.row(0).transpose();
    G = s.x.bottomRows(3).transpose();
    const Eigen::MatrixXd res = Y - A * s.x;
    const double dof = std::max(1.0, static_cast<double>(n - 4));
    for (int i = 0; i < 3; ++i) {
      const double var = res.col(i).squaredNorm() / dof;
      fit.model.bias_sd_dps[i] = std::sqrt(var * s.unscaled_covariance(0, 0));
      for (int j = 0; j < 3; ++j)
        fit.model.handheld.g_sensitivity_sd(i, j) = std::sqrt(var * s.unscaled_covariance(j + 1, j + 1));
    }
  }

  void gravity_spread() {
    std::vector<double> raw, cal;
    for (PoseResult& p : fit.poses) {
      p.gravity_raw_mps2 = p.interval.accel_mean_mps2.norm();
      p.gravity_cal_mps2 = force(p.interval.accel_mean_mps2).norm();
      raw.push_back(p.gravity_raw_mps2);
      cal.push_back(p.gravity_cal_mps2);
    }
    fit.model.handheld.gravity_sd_before_mps2 = sd_of(raw);
    fit.model.handheld.gravity_sd_after_mps2 = sd_of(cal);
  }

  void scale_warnings() {
    for (int i = 0; i < 3; ++i) {
      const double rel = fit.model.K_sd(i, i) / std::abs(fit.model.K()(i, i));
      if (rel > o.limits.scale_warning_fraction)
        warn(o.procedure == ProcedureKind::ferraris
                 ? fmt::format("the gyro's {} scale is uncertain by {:.2f} % (1 sigma): the poses sit some {:.1f} deg "
                               "off their faces (the accelerometer's residuals); squarer poses narrow it",
                               axis_letter(i), 100 * rel, std::sqrt(accel_tilt_var) / kDegToRad)
                 : fmt::format("the gyro's {} scale is uncertain by {:.2f} % (1 sigma): a longer or richer session "
                               "narrows it",
                               axis_letter(i), 100 * rel));
    }
  }

  // The fitted gyro into fit.model, beside the accelerometer part and the statistics it holds.
  void set_gyro(const Eigen::Vector3d& b,
                const Eigen::Matrix3d& K,
                const Eigen::Matrix3d& K_sd,
                const Eigen::Matrix3d* G) {
    LinearModel model(b, K);
    const AccelCorrection& a = *fit.model.accel_correction();
    model.set_accel(a.bias_mps2, a.K);
    if (G) model.set_g_sensitivity(*G);
    model.handheld = fit.model.handheld;
    model.bias_sd_dps = fit.model.bias_sd_dps;
    model.K_sd = K_sd;
    fit.model = std::move(model);
  }

  // The gyro bias b0 (the mean of `seconds` of rest), its standard error from the noise, and with
  // the g-sensitivity, b and G fitted over the rests instead; returns G, or null without it.
  const Eigen::Matrix3d* fit_bias(Eigen::Vector3d& b, Eigen::Matrix3d& G, double seconds);
  // Throws when a Levenberg-Marquardt stage stopped at its iteration limit, naming the stage.
  void require_converged(const LmResult& r, const char* stage) const;

  void multi_position();
  void ferraris();

  // multi-position's steps
  struct Motion {
    std::size_t first, last;
    std::size_t from_pose, to_pose;
    std::vector<Eigen::Vector3d> rates;  // unbiased raw rates, rows first .. last - 1
  };
  void check_pose_count();
  LmResult fit_accel_magnitudes();
  std::vector<Motion> collect_motions(const Eigen::Vector3d& b, const Eigen::Matrix3d* G);
  void fit_gyro_directions(const std::vector<Motion>& motions,
                           const LmResult& accel,
                           const Eigen::Vector3d& b,
                           const Eigen::Matrix3d* G);

  // ferraris's steps
  struct FacePose {
    Face face;
    StaticInterval pose;  // the rests on the face, pooled
  };
  struct TurnWindow {
    int axis;
    std::size_t first, last;
    Eigen::Vector3d up;  // raw accelerometer mean of the pose
  };
  using Windows = std::array<std::optional<TurnWindow>, 3>;
  std::vector<FacePose> pool_faces();
  void fit_accel_faces(const std::vector<FacePose>& faces);
  Windows find_turn_windows(const std::vector<FacePose>& faces, const Eigen::Vector3d& b, const Eigen::Matrix3d* G);
  Eigen::Vector3d integral(std::size_t first,
                           std::size_t last,
                           const Eigen::Vector3d& b,
                           const Eigen::Matrix3d* G) const;
  void fit_K_from_turns(const std::vector<FacePose>& faces,
                        const Windows& windows,
                        const Eigen::Vector3d& b,
                        const Eigen::Matrix3d* G);
  Eigen::Matrix3d tilt_spread(const std::vector<FacePose>& faces,
                              const Windows& windows,
                              const Eigen::Matrix3d& V,
                              const Eigen::Vector3d& theta,
                              const Eigen::Matrix3d& K) const;
  double accel_tilt_var = 0;  // ferraris: the poses' tilt off their faces, rad^2, from the accelerometer's fit
};

}  // namespace gyrocal::internal
