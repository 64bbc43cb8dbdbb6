// The export of the asymmetric linear model: K with each axis's scale factor taken by the sign of
// its rate, as eight octant inverses (and the mean one for the Newton start).
#include "gyrocal/models/asymmetric.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

// K with the diagonal of octant s: bit i set takes axis i's positive scale factor.
Eigen::Matrix3d octant_k(const AsymmetricLinearModel& model, unsigned s) {
  Eigen::Matrix3d M = model.K();
  for (int i = 0; i < 3; ++i) M(i, i) = (s >> i) & 1u ? model.scale_pos()[i] : model.scale_neg()[i];
  return M;
}

template <class R>
class AsymForm final : public RealCompensator<R, typename Rt<R>::AsymModelData> {
 public:
  explicit AsymForm(const AsymmetricLinearModel& model) {
    put3(this->model_data.bias_dps, model.bias_dps());
    put9(this->model_data.mean_inv, inverse(model.K()) - Eigen::Matrix3d::Identity());
    for (unsigned s = 0; s < 8; ++s)
      put9(this->model_data.octant_inv[s], inverse(octant_k(model, s)) - Eigen::Matrix3d::Identity());
  }
  std::string c_definitions(const std::string& p) const override {
    std::string octants = "{";
    for (unsigned s = 0; s < 8; ++s) octants += (s ? ", " : "") + reals(this->model_data.octant_inv[s], 9);
    return model_init(p, "asym_model",
                      fmt::format("{{{}, {}, {}}}}}", reals(this->model_data.bias_dps, 3),
                                  reals(this->model_data.mean_inv, 9), octants));
  }
  std::string kernel() const override { return "asym"; }
  std::size_t data_bytes() const override { return sizeof(this->model_data); }
};

class QAsymForm final : public FixedCompensator<rt::q31::q_asym_model> {
 public:
  QAsymForm(const AsymmetricLinearModel& model, double lsb) {
    const Eigen::Vector3d& b = model.bias_dps();
    const Eigen::Matrix3d mean = inverse(model.K());
    model_data.mean = make_affine(mean / lsb, mean * b, kQ31RateFractionBits);
    for (unsigned s = 0; s < 8; ++s) {
      const Eigen::Matrix3d inv = inverse(octant_k(model, s));
      model_data.octant[s] = make_affine(inv / lsb, inv * b, kQ31RateFractionBits);
    }
  }
  std::string c_definitions(const std::string& p) const override {
    std::string octants = "{";
    for (unsigned s = 0; s < 8; ++s) octants += (s ? ", " : "") + affine_init(model_data.octant[s]);
    return model_init(p, "q_asym_model", fmt::format("{{{}, {}}}}}", affine_init(model_data.mean), octants));
  }
  std::string kernel() const override { return "q_asym"; }
  std::size_t data_bytes() const override { return sizeof(model_data); }
};

template <class M>
constexpr bool kAsymOrder = in_order({offsetof(M, bias_dps), offsetof(M, mean_inv), offsetof(M, octant_inv)});
static_assert(kAsymOrder<rt::f64::asym_model> && kAsymOrder<rt::f32::asym_model>,
              "AsymForm::c_definitions writes the fields of asym_model in another order");
static_assert(in_order({offsetof(rt::q31::q_asym_model, mean), offsetof(rt::q31::q_asym_model, octant)}),
              "QAsymForm::c_definitions writes the fields of q_asym_model in another order");

}  // namespace

ExportType linear_asym_export_type() {
  return {.model = AsymmetricLinearModel::kType,
          .make = make_form<AsymForm, QAsymForm, AsymmetricLinearModel>,
          .fit_lines =
              [](const Model& m) { return residual_rms_lines(model_as<AsymmetricLinearModel>(m).residual_rms_dps); },
          .zero_rate_output = [](const Model& m) { return model_as<AsymmetricLinearModel>(m).bias_dps(); }};
}

}  // namespace gyrocal
