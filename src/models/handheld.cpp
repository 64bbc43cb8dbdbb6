#include "gyrocal/models/handheld.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <map>
#include <optional>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lm.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/rotation.hpp"
#include "gyrocal/core/text.hpp"

namespace gyrocal {

namespace {

const char* const kAccelNames[] = {"ax", "ay", "az"};

// A scale factor uncertain by more than this (1 sigma, relative) is warned of: a session that
// improves little on a MEMS gyro's datasheet tolerance (the MPU-6050's +-3 %). A good Ferraris
// session with poses 2 deg off their faces gives some 0.2 %, a multi-position one 0.02 %.
constexpr double kScaleWarningFraction = 0.005;
// The fewest samples an annotated rest may have (H64: thousands of rests of 2 samples each gave a
// calibration).
constexpr std::size_t kMinRestSamples = 10;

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
          seen = seen || sign * u[i] > 0.5;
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
    if (!s.full_rank() || !(s.condition_number < 1e8))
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
      if (rel > kScaleWarningFraction)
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
  struct Face {
    std::string name;
    StaticInterval pose;  // the rests on the face, pooled
  };
  struct TurnWindow {
    int axis;
    std::size_t first, last;
    Eigen::Vector3d up;  // raw accelerometer mean of the pose
  };
  using Windows = std::array<std::optional<TurnWindow>, 3>;
  std::vector<Face> pool_faces();
  void fit_accel_faces(const std::vector<Face>& faces);
  Windows find_turn_windows(const std::vector<Face>& faces, const Eigen::Vector3d& b, const Eigen::Matrix3d* G);
  Eigen::Vector3d integral(std::size_t first,
                           std::size_t last,
                           const Eigen::Vector3d& b,
                           const Eigen::Matrix3d* G) const;
  void fit_K_from_turns(const std::vector<Face>& faces,
                        const Windows& windows,
                        const Eigen::Vector3d& b,
                        const Eigen::Matrix3d* G);
  Eigen::Matrix3d tilt_spread(const std::vector<Face>& faces,
                              const Windows& windows,
                              const Eigen::Matrix3d& V,
                              const Eigen::Vector3d& theta,
                              const Eigen::Matrix3d& K) const;
  double accel_tilt_var = 0;  // ferraris: the poses' tilt off their faces, rad^2, from the accelerometer's fit
};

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
  if (!(L.diagonal().minCoeff() > 0.5 && L.diagonal().maxCoeff() < 2.0) || !a.p.allFinite())
    throw_at(log.source, 0,
             "the accelerometer fit did not converge to a plausible sensor (scale factors outside 0.5 to 2): "
             "check the units of ax,ay,az (m/s^2) and that the poses are static");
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
  if (gr.condition_number > 1e4)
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

// ---- ferraris

// Each rest named by the axis that points up, and the rests of one face pooled, in the order of
// the face's first rest.
std::vector<Session::Face> Session::pool_faces() {
  std::vector<Face> faces;
  std::map<std::string, std::vector<std::size_t>> rests_of;
  for (std::size_t k = 0; k < rests.size(); ++k) {
    std::string face = names[k];
    if (face.empty() || face.ends_with("_rot")) face = face_name(rests[k].accel_mean_mps2);
    if (face.empty()) {
      warn(fmt::format("the rest at {:.1f} to {:.1f} s is more than 30 deg from every face: left out", rests[k].start_s,
                       rests[k].end_s));
      continue;
    }
    names[k] = face;
    if (!rests_of.count(face)) faces.push_back({face, rests[k]});
    rests_of[face].push_back(k);
  }
  std::string missing;
  for (const char* f : {"x_p", "x_a", "y_p", "y_a", "z_p", "z_a"})
    if (!rests_of.count(f)) missing += std::string(missing.empty() ? "" : ", ") + f;
  if (!missing.empty())
    warn("no rest on face(s) " + missing +
         ": the accelerometer's bias and scale of those axes rest on fewer poses (see their standard errors)");
  for (Face& f : faces) {
    Eigen::Vector3d ga = Eigen::Vector3d::Zero(), aa = Eigen::Vector3d::Zero();
    double w = 0;
    for (std::size_t k : rests_of[f.name]) {
      const double nk = static_cast<double>(rests[k].samples());
      ga += nk * rests[k].gyro_mean_dps;
      aa += nk * rests[k].accel_mean_mps2;
      w += nk;
    }
    f.pose.gyro_mean_dps = ga / w;
    f.pose.accel_mean_mps2 = aa / w;
    fit.poses.push_back({f.name, f.pose});
  }
  if (faces.size() < 4)
    throw_at(log.source, 0,
             fmt::format("rests on {} face(s) found: the six-position calibration needs 4 faces at the least (all 6 "
                         "recommended)",
                         faces.size()));
  return faces;
}

// The accelerometer: a = b + K f, f = +-g along the face's axis, by least squares. Its residuals
// are the poses' tilt off their faces (and the noise of their means).
void Session::fit_accel_faces(const std::vector<Face>& faces) {
  const double g0 = o.gravity_mps2;
  const Eigen::Index np = static_cast<Eigen::Index>(faces.size());
  Eigen::MatrixXd A(np, 4), Y(np, 3);
  double samples = 0;
  for (Eigen::Index k = 0; k < np; ++k) {
    const Face& f = faces[static_cast<std::size_t>(k)];
    A.row(k) << 1.0, (g0 * face_up(f.name)).transpose();
    Y.row(k) = f.pose.accel_mean_mps2.transpose();
    samples += 1.0 / static_cast<double>(std::max<std::size_t>(f.pose.samples(), 1));
  }
  const LsqSolution s = least_squares(A, Y);
  if (!s.full_rank())
    throw_at(log.source, 0, "the faces found do not determine the accelerometer: each axis needs a face up or down");
  fit.model.set_accel(s.x.row(0).transpose(), s.x.bottomRows(3).transpose());
  const Eigen::MatrixXd res = Y - A * s.x;
  // The harmonic mean of the faces' sample counts: the noise variance of a face's mean is the
  // sample variance over it.
  const double samples_per_face = static_cast<double>(np) / samples;
  double tilt = 0;
  for (int i = 0; i < 3; ++i) {
    // With 4 faces the fit is exact; the noise of the means then bounds the error.
    const double var = np > 4 ? res.col(i).squaredNorm() / static_cast<double>(np - 4)
                              : fit.detection.accel_noise_var_mps4[i] / samples_per_face;
    tilt += var / 3;
    fit.model.handheld.accel_bias_sd_mps2[i] = std::sqrt(var * s.unscaled_covariance(0, 0));
    for (int j = 0; j < 3; ++j)
      fit.model.handheld.accel_K_sd(i, j) = std::sqrt(var * s.unscaled_covariance(j + 1, j + 1));
  }
  // A pose tilted by d (about each horizontal axis) moves its two horizontal rows by g d and the
  // vertical one to second order only: the mean over the rows is 2/3 of g^2 d^2.
  accel_tilt_var = 1.5 * tilt / (g0 * g0);
}

Eigen::Vector3d Session::integral(std::size_t first,
                                  std::size_t last,
                                  const Eigen::Vector3d& b,
                                  const Eigen::Matrix3d* G) const {
  const std::vector<double>& t = log.t_s();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (std::size_t r = first; r < last; ++r) v += unbiased(r, b, G) * (t[r + 1] - t[r]);
  return v;
}

// The turns: as annotated (x_rot ...), or the largest motion between two rests on one face.
Session::Windows Session::find_turn_windows(const std::vector<Face>& faces,
                                            const Eigen::Vector3d& b,
                                            const Eigen::Matrix3d* G) {
  Windows windows;
  bool annotated = false;
  for (const auto& [name, rows] : o.parts)
    if (name.ends_with("_rot")) {
      annotated = true;
      const int axis = name[0] - 'x';
      // The pose turned in: the face of that axis, up (or down).
      Eigen::Vector3d up = Eigen::Vector3d::Unit(axis);
      for (const Face& f : faces)
        if (f.name[0] == name[0]) {
          up = f.pose.accel_mean_mps2;
          if (f.name[2] == 'p') break;
        }
      windows[static_cast<std::size_t>(axis)] = TurnWindow{axis, rows.first, rows.second, up};
    }
  if (annotated) return windows;
  for (std::size_t k = 0; k + 1 < rests.size(); ++k) {
    if (names[k].empty() || names[k] != names[k + 1]) continue;
    const int axis = names[k][0] - 'x';
    const Eigen::Vector3d v = integral(rests[k].last, rests[k + 1].first, b, G);
    if (!(std::abs(v[axis]) > 0.5 * std::abs(o.turn_deg))) continue;
    auto& w = windows[static_cast<std::size_t>(axis)];
    if (!w || std::abs(v[axis]) > std::abs(integral(w->first, w->last, b, G)[axis]))
      w = TurnWindow{axis, rests[k].last, rests[k + 1].first,
                     0.5 * (rests[k].accel_mean_mps2 + rests[k + 1].accel_mean_mps2)};
  }
  return windows;
}

// How far K moves when the poses' assumed faces are tilted as much as the accelerometer's fit says
// they were: the faces' directions drawn at random tilts (the residuals' spread, about each
// horizontal axis), the accelerometer refitted, the turns' verticals recomputed, K refitted. The
// RMS of K's change over the draws is its standard error from the tilt: first order for the
// cross-axis terms, second order (and a bias) for the scale factors, which a linear propagation
// of K_a's errors would get wrong by an order of magnitude.
Eigen::Matrix3d Session::tilt_spread(const std::vector<Face>& faces,
                                     const Windows& windows,
                                     const Eigen::Matrix3d& V,
                                     const Eigen::Vector3d& theta,
                                     const Eigen::Matrix3d& K) const {
  constexpr int kDraws = 256;
  const double sigma = std::sqrt(accel_tilt_var);
  const double g0 = o.gravity_mps2;
  const Eigen::Index np = static_cast<Eigen::Index>(faces.size());
  Rng rng(1, Stream::handheld_tilt);
  Eigen::Matrix3d sum2 = Eigen::Matrix3d::Zero();
  Eigen::MatrixXd A(np, 4), Y(np, 3);
  for (Eigen::Index k = 0; k < np; ++k) Y.row(k) = faces[static_cast<std::size_t>(k)].pose.accel_mean_mps2.transpose();
  for (int draw = 0; draw < kDraws; ++draw) {
    for (Eigen::Index k = 0; k < np; ++k) {
      const Eigen::Vector3d up = face_up(faces[static_cast<std::size_t>(k)].name);
      const int axis = up.cwiseAbs().maxCoeff() == std::abs(up[0]) ? 0 : std::abs(up[1]) > 0.5 ? 1 : 2;
      Eigen::Vector3d tilted = up;
      tilted[(axis + 1) % 3] += sigma * rng.normal();
      tilted[(axis + 2) % 3] += sigma * rng.normal();
      A.row(k) << 1.0, (g0 * tilted.normalized()).transpose();
    }
    const LsqSolution s = least_squares(A, Y);
    const Eigen::Vector3d ba = s.x.row(0).transpose();
    const Eigen::Matrix3d Ki = Eigen::Matrix3d(s.x.bottomRows(3).transpose()).inverse();
    Eigen::Matrix3d U = Eigen::Matrix3d::Identity();
    for (int i = 0; i < 3; ++i)
      if (const auto& w = windows[static_cast<std::size_t>(i)]) U.col(i) = theta[i] * (Ki * (w->up - ba)).normalized();
    const Eigen::Matrix3d d = V * U.inverse() - K;
    sum2 += d.cwiseProduct(d);
  }
  return (sum2 / kDraws).cwiseSqrt();
}

// K [theta u_x, theta u_y, theta u_z] = [v_x, v_y, v_z]; a missing turn keeps the nominal column.
void Session::fit_K_from_turns(const std::vector<Face>& faces,
                               const Windows& windows,
                               const Eigen::Vector3d& b,
                               const Eigen::Matrix3d* G) {
  const std::vector<double>& t = log.t_s();
  Eigen::Matrix3d U = Eigen::Matrix3d::Identity(), V = Eigen::Matrix3d::Identity(), noise = Eigen::Matrix3d::Zero();
  Eigen::Vector3d theta = Eigen::Vector3d::Ones();
  std::string no_turn;
  for (int i = 0; i < 3; ++i) {
    const auto& w = windows[static_cast<std::size_t>(i)];
    if (!w) {
      no_turn += std::string(no_turn.empty() ? "" : ", ") + fmt::format("{}_rot", axis_letter(i));
      continue;
    }
    if (const int axis = saturated_axis(w->first, w->last); axis >= 0)
      warn(
          fmt::format("{}_rot saturates the gyro (|g{}| reaches {:g} deg/s): its K column is too small; turn more "
                      "slowly",
                      axis_letter(i), axis_letter(axis), o.full_scale_dps));
    const Eigen::Vector3d v = integral(w->first, w->last, b, G);
    const Eigen::Vector3d u = force(w->up).normalized();
    // The direction of the turn is read from the data: either sign is accepted.
    theta[i] = (v.dot(u) >= 0 ? 1.0 : -1.0) * std::abs(o.turn_deg);
    U.col(i) = theta[i] * u;
    V.col(i) = v;
    // The gyro's noise and bias error over the turn.
    const double T = t[w->last] - t[w->first];
    for (int r = 0; r < 3; ++r)
      noise(r, i) = std::hypot(noise_density(r) * std::sqrt(T), fit.model.bias_sd_dps[r] * T) / std::abs(o.turn_deg);
    TurnResult tr;
    tr.name = fmt::format("{}_rot", axis_letter(i));
    tr.axis = i;
    tr.first = w->first;
    tr.last = w->last;
    tr.start_s = t[w->first];
    tr.end_s = t[w->last];
    for (std::size_t r = w->first; r <= w->last; ++r)
      tr.peak_rate_dps = std::max(tr.peak_rate_dps, std::abs(log.raw_dps(i)[r]));
    tr.raw_angle_deg = v[i];
    tr.expected_deg = theta[i];
    if (o.turn_deg * theta[i] < 0)
      warn(fmt::format("{}: the data turn {} about {}; --turn-deg says {:+g}: the data's direction is used", tr.name,
                       theta[i] > 0 ? "counter-clockwise (+)" : "clockwise (-)", axis_letter(i), o.turn_deg));
    if (std::abs(std::abs(v[i]) - std::abs(o.turn_deg)) > 0.2 * std::abs(o.turn_deg))
      warn(
          fmt::format("{}: the raw gyro integrates to {:.1f} deg, far from the {:g} deg expected: check "
                      "--turn-deg and the annotation",
                      tr.name, v[i], std::abs(o.turn_deg)));
    fit.turns.push_back(tr);
  }
  if (!no_turn.empty())
    warn("no turn found for " + no_turn +
         ": the gyro's K column(s) of that axis are not calibrated (kept at the nominal 1 on the diagonal, 0 "
         "across)");
  const Eigen::Matrix3d K = V * U.inverse();
  require_invertible(K, log.source, "the fitted K");
  const Eigen::Matrix3d tilt = tilt_spread(faces, windows, V, theta, K);
  Eigen::Matrix3d Ksd = (noise.cwiseProduct(noise) + tilt.cwiseProduct(tilt)).cwiseSqrt();
  for (int i = 0; i < 3; ++i)
    if (!windows[static_cast<std::size_t>(i)]) Ksd.col(i).setZero();
  set_gyro(b, K, Ksd, G);
}

void Session::ferraris() {
  const std::vector<Face> faces = pool_faces();
  fit_accel_faces(faces);
  // The gyro bias: the mean over all rests (or with G).
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double total = 0;
  for (const StaticInterval& r : rests) {
    b += static_cast<double>(r.samples()) * r.gyro_mean_dps;
    total += static_cast<double>(r.samples());
  }
  b /= total;
  Eigen::Matrix3d G;
  const Eigen::Matrix3d* Gp = fit_bias(b, G, total / fit.detection.sample_rate_hz);
  fit_K_from_turns(faces, find_turn_windows(faces, b, Gp), b, Gp);
}

// A log in raw counts read as deg/s and m/s^2 finds no rest and would be told to adjust the
// detector: told what it is instead. A hand-held session spends most of its time still, so the
// medians are the rests' values: |a| near g, and each gyro axis near its bias, which no MEMS gyro
// has beyond +-50 deg/s (the MPU-6050's zero-rate output is within +-20 deg/s, its datasheet 6.1).
void check_units(const RateLog& log, double gravity_mps2) {
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  if (log.rows() == 0) return;
  std::vector<double> norm(log.rows());
  for (std::size_t r = 0; r < log.rows(); ++r)
    norm[r] = std::hypot(log.column(kAccelNames[0])[r], log.column(kAccelNames[1])[r], log.column(kAccelNames[2])[r]);
  const double a = median(std::move(norm));
  if (a > 3 * gravity_mps2)
    throw_at(log.source, 0,
             fmt::format("ax,ay,az read {:.6g} at their median |a|, not about {:g} m/s^2: raw counts? give "
                         "--accel-lsb-per-g (16384 for an MPU-6050 at +-2 g)",
                         a, gravity_mps2));
  if (a < 0.3 * gravity_mps2)
    throw_at(log.source, 0,
             fmt::format("ax,ay,az read {:.6g} at their median |a|, not about {:g} m/s^2: in g? they are read in m/s^2",
                         a, gravity_mps2));
  for (int i = 0; i < 3; ++i) {
    const double g = median(log.raw_dps(i));
    if (std::abs(g) > 50)
      throw_at(
          log.source, 0,
          fmt::format("g{} reads {:.6g} at its median, most of a hand-held session at rest: no gyro's bias is that "
                      "large in deg/s. Raw counts? give --lsb-per-dps (131 for an MPU-6050 at +-250 deg/s)",
                      axis_letter(i), g));
  }
}

}  // namespace

void HandheldFitOptions::validate() const {
  if (!(std::abs(turn_deg) >= 10 && std::abs(turn_deg) <= 3600))
    throw_usage(fmt::format("--turn-deg: expected a turn of 10 to 3600 deg either way, not {:g}", turn_deg));
  if (!(full_scale_dps > 0)) throw_usage("--full-scale-dps: expected the gyro's range, > 0 deg/s");
  if (!(gravity_mps2 > 9.7 && gravity_mps2 < 9.9))
    throw_usage(fmt::format("--gravity-mps2: expected Earth's gravity, 9.78 to 9.84 m/s^2, not {:g}", gravity_mps2));
  detect.validate();
}

Parts read_parts(const std::string& path, ProcedureKind kind) {
  return with_json_errors(path, [&] {
    const Json doc = read_json_file(path);
    if (!doc.is_object() || doc.empty()) throw_at(path, 0, "expected an object {\"name\": [first_row, last_row], ...}");
    Parts parts;
    const JsonObject o(doc, path);
    for (const auto& [name, v] : doc.items()) {
      const bool turn = name.size() == 5 && name.ends_with("_rot") && name[0] >= 'x' && name[0] <= 'z';
      if (kind == ProcedureKind::ferraris && !turn) (void)face_up(name);
      if (kind == ProcedureKind::multi_position && name.ends_with("_rot"))
        o.fail(name, "a static pose: multi-position sessions have no annotated turns");
      if (!v.is_array() || v.size() != 2 || !v[0].is_number_unsigned() || !v[1].is_number_unsigned())
        o.fail(name, "[first_row, last_row]: two whole numbers, data rows counted from 0");
      const std::size_t a = v[0].get<std::size_t>(), b = v[1].get<std::size_t>();
      if (b <= a) o.fail(name, "first_row < last_row");
      parts.emplace_back(name, std::make_pair(a, b));
    }
    return parts;
  });
}

HandheldFit fit_handheld(const RateLog& log, const HandheldFitOptions& o, const StaticDetection* detection) {
  o.validate();
  for (const char* name : kAccelNames)
    if (!log.has(name))
      throw_at(log.source, 0,
               "the log has no ax,ay,az: a calibration without a rate table needs the accelerometer (m/s^2, or "
               "counts with --accel-lsb-per-g)");
  check_units(log, o.gravity_mps2);
  HandheldFit fit;
  fit.procedure = o.procedure;
  fit.detection = detection ? *detection : detect_static(log, o.detect);
  Session s{log, o, fit, {}, {}};
  if (!o.parts.empty()) {
    std::vector<std::pair<std::size_t, std::pair<std::string, std::pair<std::size_t, std::size_t>>>> rests;
    for (const auto& [name, rows] : o.parts) {
      if (rows.second >= log.rows())
        throw_at(log.source, 0,
                 fmt::format("--parts: {} ends at row {}, but the log has {} data rows (0 to {})", name, rows.second,
                             log.rows(), log.rows() - 1));
      if (!name.ends_with("_rot") && rows.second - rows.first + 1 < kMinRestSamples)
        throw_at(log.source, 0,
                 fmt::format("--parts: the rest {} has {} rows: a rest needs {} samples at the least to average the "
                             "noise (a second or more is recommended)",
                             clipped(name), rows.second - rows.first + 1, kMinRestSamples));
      if (!name.ends_with("_rot")) rests.push_back({rows.first, {name, rows}});
    }
    std::sort(rests.begin(), rests.end());
    for (const auto& [first, part] : rests) {
      s.rests.push_back(interval_of(log, part.second.first, part.second.second));
      s.names.push_back(part.first);
    }
  } else {
    s.rests = fit.detection.intervals;
    for (std::size_t k = 0; k < s.rests.size(); ++k)
      s.names.push_back(o.procedure == ProcedureKind::multi_position
                            ? (k == 0 ? std::string("initial_rest") : fmt::format("pose_{}", k))
                            : std::string());
  }
  for (const StaticInterval& r : s.rests)
    if (!(r.accel_mean_mps2.norm() > 0.3 * o.gravity_mps2 && r.accel_mean_mps2.norm() < 3 * o.gravity_mps2))
      throw_at(log.source, 0,
               fmt::format("the rest at {:.1f} to {:.1f} s has |a| = {:.3g}: not gravity in m/s^2 (raw counts need "
                           "--accel-lsb-per-g)",
                           r.start_s, r.end_s, r.accel_mean_mps2.norm()));
  if (o.procedure == ProcedureKind::multi_position)
    s.multi_position();
  else
    s.ferraris();
  fit.model.handheld.procedure = o.procedure;
  fit.model.handheld.poses = fit.poses.size();
  s.gravity_spread();
  s.scale_warnings();
  return fit;
}

std::string handheld_report(const HandheldFit& fit) {
  const bool mp = fit.procedure == ProcedureKind::multi_position;
  std::string s = fmt::format("{:<14} {:>9} {:>9} {:>7} {:>14} {:>14}{}\n", "pose", "start_s", "end_s", "samples",
                              "|a| raw m/s^2", "|f| cal m/s^2", mp ? fmt::format(" {:>12}", "dir err deg") : "");
  for (const PoseResult& p : fit.poses)
    s += fmt::format(
        "{:<14} {:>9.2f} {:>9.2f} {:>7} {:>14.4f} {:>14.4f}{}\n", p.name, p.interval.start_s, p.interval.end_s,
        p.interval.samples(), p.gravity_raw_mps2, p.gravity_cal_mps2,
        mp ? fmt::format(" {:>12}",
                         p.direction_error_deg >= 0 ? fmt::format("{:.3f}", p.direction_error_deg) : std::string())
           : std::string());
  if (!fit.turns.empty()) {
    // Each turn fixes its own column of K, so the calibrated angle equals the expected one by
    // construction: what tells a good turn is the raw angle's distance from it, and its rate.
    s += fmt::format("\n{:<8} {:>9} {:>9} {:>12} {:>16} {:>16} {:>14} {:>13}\n", "turn", "start_s", "end_s",
                     "duration_s", "peak rate deg/s", "raw angle deg", "expected deg", "raw error %");
    for (const TurnResult& t : fit.turns)
      s += fmt::format("{:<8} {:>9.2f} {:>9.2f} {:>12.2f} {:>16.1f} {:>16.3f} {:>14.1f} {:>+13.3f}\n", t.name,
                       t.start_s, t.end_s, t.end_s - t.start_s, t.peak_rate_dps, t.raw_angle_deg, t.expected_deg,
                       100 * (t.raw_angle_deg - t.expected_deg) / t.expected_deg);
  }
  return s;
}

FrameTruth truth_in_frame(const Eigen::Vector3d& gyro_bias_dps,
                          const Eigen::Matrix3d& gyro_S,
                          const Eigen::Vector3d& accel_bias_mps2,
                          const Eigen::Matrix3d& accel_S,
                          ProcedureKind procedure) {
  FrameTruth t{gyro_bias_dps, gyro_S, accel_bias_mps2, accel_S};
  if (procedure == ProcedureKind::multi_position) {
    // accel_S = L Q: the QR factorisation of accel_S^T = Q^T L^T, signs fixed so that diag(L) > 0.
    const Eigen::HouseholderQR<Eigen::Matrix3d> qr(accel_S.transpose());
    Eigen::Matrix3d Qt = qr.householderQ();
    Eigen::Matrix3d R = qr.matrixQR().triangularView<Eigen::Upper>();
    for (int i = 0; i < 3; ++i)
      if (R(i, i) < 0) {
        R.row(i) *= -1;
        Qt.col(i) *= -1;
      }
    t.accel_K = R.transpose();
    t.gyro_K = gyro_S * Qt;  // S_g Q^T, Q = Qt^T
  }
  return t;
}

}  // namespace gyrocal
