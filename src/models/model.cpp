#include "gyrocal/models/model.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <vector>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"

namespace gyrocal {

unsigned Model::blind_axes(const Eigen::Vector3d&) const { return 0; }

void Model::rate_dps_batch_flagged(
    const double* const in[3], double* const out[3], unsigned* blind, std::size_t n, unsigned threads) const {
  for (std::size_t r = 0; r < n; ++r) blind[r] = blind_axes({in[0][r], in[1][r], in[2][r]});
  rate_dps_batch(in, out, n, threads);
}

void Model::rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned) const {
  for (std::size_t r = 0; r < n; ++r) {
    const Eigen::Vector3d w = rate_dps(Eigen::Vector3d(in[0][r], in[1][r], in[2][r]));
    out[0][r] = w[0];
    out[1][r] = w[1];
    out[2][r] = w[2];
  }
}

void Model::rate_dps_rows(const double* in, double* out, std::size_t n, unsigned threads) const {
  constexpr std::size_t kBlock = 2048;  // six columns of it stay in a core's cache
  std::array<std::vector<double>, 3> a, w;
  for (int i = 0; i < 3; ++i) a[i].resize(std::min(n, kBlock)), w[i].resize(std::min(n, kBlock));
  const double* ip[3] = {a[0].data(), a[1].data(), a[2].data()};
  double* op[3] = {w[0].data(), w[1].data(), w[2].data()};
  for (std::size_t first = 0; first < n; first += kBlock) {
    const std::size_t m = std::min(kBlock, n - first);
    const double* row = in + 3 * first;
    for (std::size_t r = 0; r < m; ++r)
      for (std::size_t i = 0; i < 3; ++i) a[i][r] = row[3 * r + i];
    rate_dps_batch(ip, op, m, threads);
    double* o = out + 3 * first;
    for (std::size_t r = 0; r < m; ++r)
      for (std::size_t i = 0; i < 3; ++i) o[3 * r + i] = w[i][r];
  }
}

std::optional<Eigen::Vector3d> solve_zero_rate_dps(const Model& model) {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::Vector3d f = model.rate_dps(x);
    Eigen::Matrix3d J;
    for (int j = 0; j < 3; ++j) {
      Eigen::Vector3d h = x;
      h[j] += 1e-4;
      J.col(j) = (model.rate_dps(h) - f) / 1e-4;
    }
    const Eigen::Vector3d step = J.fullPivLu().solve(f);
    x -= step;
    if (step.cwiseAbs().maxCoeff() < 1e-10) break;
  }
  if (!x.allFinite() || model.rate_dps(x).cwiseAbs().maxCoeff() > 1e-6) return std::nullopt;
  return x;
}

void require_invertible(const Eigen::Matrix3d& K, const std::string& source, const std::string& what) {
  if (!K.allFinite()) throw_at(source, 0, what + ": every entry must be a finite number");
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(K).singularValues();
  const double condition = sv[2] > 0 ? sv[0] / sv[2] : INFINITY;
  if (!(condition <= kMaxConditionNumber))
    throw_at(source, 0,
             fmt::format("{}: the scale-factor matrix is {} (condition number {:.3g}, at most {:g} accepted) and "
                         "cannot be inverted to compensate",
                         what, std::isinf(condition) ? "singular" : "ill-conditioned", condition, kMaxConditionNumber));
}

void require_no_settings(const Json& settings, const std::string& model) {
  if (!settings.is_null() && !(settings.is_object() && settings.empty()))
    throw_usage("the " + model + " model takes no settings");
}

Eigen::Vector3d compensated_rate_dps(const Model& model,
                                     const Eigen::Vector3d& raw_dps,
                                     const Eigen::Vector3d* accel_mps2) {
  const AccelCorrection* a = model.accel_correction();
  if (!a || !a->has_g_sensitivity) return model.rate_dps(raw_dps);
  if (!accel_mps2) throw Error("the model removes the gyro's g-sensitivity, which needs the accelerometer");
  return model.rate_dps(raw_dps - a->g_sensitivity_dps_per_mps2 * a->specific_force_mps2(*accel_mps2));
}

}  // namespace gyrocal
