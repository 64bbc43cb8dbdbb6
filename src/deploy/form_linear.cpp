// The export of the linear model w = K^-1 (raw - b): its numeric forms, its fit statistics, and
// what a flight stack's offsets drop of it. With a hand-held calibration's accelerometer part,
// the header carries that part too (accel_part.cpp).
#include <Eigen/SVD>

#include "gyrocal/core/units.hpp"
#include "gyrocal/models/linear.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

template <class R>
class LinearForm final : public RealCompensator<R, typename Rt<R>::LinearModelData> {
 public:
  explicit LinearForm(const LinearModel& model) {
    put3(this->model_data.bias_dps, model.bias_dps());
    put9(this->model_data.k_inv_minus_identity, model.K_inv() - Eigen::Matrix3d::Identity());
  }
  std::string c_definitions(const std::string& p) const override {
    return model_init(p, "linear_model",
                      fmt::format("{{{}, {}}}", reals(this->model_data.bias_dps, 3),
                                  reals(this->model_data.k_inv_minus_identity, 9)));
  }
  std::string kernel() const override { return "linear"; }
  std::size_t data_bytes() const override { return sizeof(this->model_data); }
};

class QLinearForm final : public FixedCompensator<rt::q31::q_linear_model> {
 public:
  QLinearForm(const LinearModel& model, double lsb) {
    model_data.map = make_affine(model.K_inv() / lsb, model.K_inv() * model.bias_dps(), kQ31RateFractionBits);
  }
  std::string c_definitions(const std::string& p) const override {
    return model_init(p, "q_linear_model", fmt::format("{{{}}}", affine_init(model_data.map)));
  }
  std::string kernel() const override { return "q_linear"; }
  std::size_t data_bytes() const override { return sizeof(model_data); }
};

void standard_error_lines(const LinearModel& m, std::vector<std::string>& lines) {
  lines.push_back("standard error of b (deg/s): " + vec3(m.bias_sd_dps, "{:.6f}"));
  for (int r = 0; r < 3; ++r)
    lines.push_back(fmt::format("standard error of K row {}: {}", "xyz"[r], vec3(m.K_sd.row(r).transpose(), "{:.6f}")));
}

std::vector<std::string> fit_lines(const Model& model) {
  const auto& m = model_as<LinearModel>(model);
  std::vector<std::string> lines;
  if (m.handheld.procedure) {
    const LinearModel::HandheldStats& h = m.handheld;
    lines.push_back(
        fmt::format("fit: a hand-held {} session, {} poses; gravity magnitude SD over the poses {:.5f} m/s^2 "
                    "raw, {:.5f} calibrated",
                    to_string(*h.procedure), h.poses, h.gravity_sd_before_mps2, h.gravity_sd_after_mps2));
    standard_error_lines(m, lines);
    if (m.accel_correction()) lines.push_back("standard error of b_a (m/s^2): " + vec3(h.accel_bias_sd_mps2, "{:.6f}"));
  } else if (m.plateaus > 0) {
    lines.push_back(fmt::format("fit: {} plateaus, condition number {:.4g}", m.plateaus, m.condition_number));
    lines.push_back("residual RMS (deg/s) x y z: " + vec3(m.residual_rms_dps, "{:.6f}"));
    standard_error_lines(m, lines);
  }
  return lines;
}

std::string more_parts(const Model& model, const ExportOptions& o, const std::string& upper) {
  const auto& m = model_as<LinearModel>(model);
  return m.accel_correction() ? accel_part_text(m, o, upper) : std::string();
}

// The raw outputs of the rates the model was calibrated over, where the model holds them.
ExportRange stack_range(const Model& model, const ExportOptions& options) {
  const auto& m = model_as<LinearModel>(model);
  if (options.range_dps > 0 || !(m.rate_range_dps.maxCoeff() > 0)) return export_range(model, options);
  ExportRange r;
  const Eigen::Vector3d reach = m.K().cwiseAbs() * m.rate_range_dps;
  r.low_dps = m.bias_dps() - reach;
  r.high_dps = m.bias_dps() + reach;
  r.source = fmt::format("the rates it was calibrated over (x +-{:.4g}, y +-{:.4g}, z +-{:.4g} deg/s)",
                         m.rate_range_dps[0], m.rate_range_dps[1], m.rate_range_dps[2]);
  return r;
}

// Exact: the stack gives raw - b = K w for the rate w, off by (K - I) w, at most the largest
// singular value of K - I times |w|.
double stack_dropped(const Model& model, std::vector<std::string>& lines) {
  const auto& m = model_as<LinearModel>(model);
  const Eigen::Matrix3d& K = m.K();
  const double share = Eigen::JacobiSVD<Eigen::Matrix3d>(K - Eigen::Matrix3d::Identity()).singularValues()[0];
  lines.push_back(fmt::format("scale factors {:.6f} {:.6f} {:.6f} (the stack assumes 1)", K(0, 0), K(1, 1), K(2, 2)));
  double cross = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      if (r != c) cross = std::max(cross, std::abs(K(r, c)));
  lines.push_back(fmt::format("misalignment: cross-axis terms up to {:.6f} (the stack assumes 0)", cross));
  if (const AccelCorrection* a = m.accel_correction(); a && a->has_g_sensitivity)
    lines.push_back(fmt::format(
        "the gyro's g-sensitivity: up to {:.4g} deg/s at 1 g",
        Eigen::JacobiSVD<Eigen::Matrix3d>(a->g_sensitivity_dps_per_mps2).singularValues()[0] * kStandardGravity));
  return share;
}

template <class M>
constexpr bool kLinearOrder = in_order({offsetof(M, bias_dps), offsetof(M, k_inv_minus_identity)});
static_assert(kLinearOrder<rt::f64::linear_model> && kLinearOrder<rt::f32::linear_model>,
              "LinearForm::c_definitions writes the fields of linear_model in another order");

}  // namespace

ExportType linear_export_type() {
  return {.model = LinearModel::kType,
          .make = make_form<LinearForm, QLinearForm, LinearModel>,
          .fit_lines = fit_lines,
          .zero_rate_output = [](const Model& m) { return model_as<LinearModel>(m).bias_dps(); },
          .more_parts = more_parts,
          .stack_range = stack_range,
          .stack_dropped = stack_dropped};
}

}  // namespace gyrocal
