// The Ferraris hand-held fit (Session::ferraris): the accelerometer from six faces, then the gyro
// from a turn about each axis between two faces.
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

// ---- ferraris

// Each rest named by the axis that points up, and the rests of one face pooled, in the order of
// the face's first rest.
std::vector<Session::FacePose> Session::pool_faces() {
  std::vector<FacePose> faces;
  std::map<std::string, std::vector<std::size_t>> rests_of;
  for (std::size_t k = 0; k < rests.size(); ++k) {
    std::optional<Face> face = Face::parse(names[k]);
    if (!face) face = face_of(rests[k].accel_mean_mps2);
    if (!face) {
      warn(fmt::format("the rest at {:.1f} to {:.1f} s is more than 30 deg from every face: left out", rests[k].start_s,
                       rests[k].end_s));
      continue;
    }
    names[k] = face->name();
    if (!rests_of.count(names[k])) faces.push_back({*face, rests[k]});
    rests_of[names[k]].push_back(k);
  }
  std::string missing;
  for (const Face& f : Face::all())
    if (!rests_of.count(f.name())) missing += std::string(missing.empty() ? "" : ", ") + f.name();
  if (!missing.empty())
    warn("no rest on face(s) " + missing +
         ": the accelerometer's bias and scale of those axes rest on fewer poses (see their standard errors)");
  for (FacePose& f : faces) {
    Eigen::Vector3d ga = Eigen::Vector3d::Zero(), aa = Eigen::Vector3d::Zero();
    double w = 0;
    for (std::size_t k : rests_of[f.face.name()]) {
      const double nk = static_cast<double>(rests[k].samples());
      ga += nk * rests[k].gyro_mean_dps;
      aa += nk * rests[k].accel_mean_mps2;
      w += nk;
    }
    f.pose.gyro_mean_dps = ga / w;
    f.pose.accel_mean_mps2 = aa / w;
    fit.poses.push_back({f.face.name(), f.pose});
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
void Session::fit_accel_faces(const std::vector<FacePose>& faces) {
  const double g0 = o.gravity_mps2;
  const Eigen::Index np = static_cast<Eigen::Index>(faces.size());
  Eigen::MatrixXd A(np, 4), Y(np, 3);
  double samples = 0;
  for (Eigen::Index k = 0; k < np; ++k) {
    const FacePose& f = faces[static_cast<std::size_t>(k)];
    A.row(k) << 1.0, (g0 * f.face.up()).transpose();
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
Session::Windows Session::find_turn_windows(const std::vector<FacePose>& faces,
                                            const Eigen::Vector3d& b,
                                            const Eigen::Matrix3d* G) {
  Windows windows;
  bool annotated = false;
  for (const auto& [name, rows] : o.parts)
    if (const std::optional<int> turn = turn_axis(name)) {
      annotated = true;
      const int axis = *turn;
      // The pose turned in: the face of that axis, up (or down).
      Eigen::Vector3d up = Eigen::Vector3d::Unit(axis);
      for (const FacePose& f : faces)
        if (f.face.axis == axis) {
          up = f.pose.accel_mean_mps2;
          if (f.face.sign > 0) break;
        }
      windows[static_cast<std::size_t>(axis)] = TurnWindow{axis, rows.first, rows.second, up};
    }
  if (annotated) return windows;
  for (std::size_t k = 0; k + 1 < rests.size(); ++k) {
    if (names[k].empty() || names[k] != names[k + 1]) continue;
    const int axis = Face::parse(names[k])->axis;  // pool_faces named every rest kept by its face
    const Eigen::Vector3d v = integral(rests[k].last, rests[k + 1].first, b, G);
    if (!(std::abs(v[axis]) > o.limits.turn_found_fraction * std::abs(o.turn_deg))) continue;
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
Eigen::Matrix3d Session::tilt_spread(const std::vector<FacePose>& faces,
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
      const Eigen::Vector3d up = faces[static_cast<std::size_t>(k)].face.up();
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
void Session::fit_K_from_turns(const std::vector<FacePose>& faces,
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
      no_turn += std::string(no_turn.empty() ? "" : ", ") + turn_name(i);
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
    tr.name = turn_name(i);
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
    if (std::abs(std::abs(v[i]) - std::abs(o.turn_deg)) > o.limits.turn_warning_fraction * std::abs(o.turn_deg))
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
  const std::vector<FacePose> faces = pool_faces();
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

}  // namespace gyrocal::internal
