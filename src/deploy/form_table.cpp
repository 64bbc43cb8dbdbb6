// The export of the table model: the linear inverse with cross-axis terms, then per axis a
// piecewise-linear map of output to rate between knots, with its blind band (kernels.inc, table).
#include "gyrocal/models/table.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

template <class R>
class TableForm final : public RealCompensator<R, typename Rt<R>::TableModelData> {
 public:
  explicit TableForm(const TableModel& model) {
    auto& m = this->model_data;
    put3(m.bias_dps, model.bias_dps());
    put9(m.k, model.K());
    put9(m.k_inv, model.K_inv());
    for (int i = 0; i < 3; ++i) {
      const AxisTable& a = model.axis(i);
      for (double v : a.output_dps) output_[i].push_back(real_of<R>(v));
      for (double v : a.rate_dps) rate_[i].push_back(real_of<R>(v));
      for (std::size_t k = 1; k < output_[i].size(); ++k)
        if (!(output_[i][k] > output_[i][k - 1]))
          throw Error(fmt::format("the table's knots of axis {} are too close to be told apart in {}", i, c_type<R>()));
      m.output_dps[i] = output_[i].data();
      m.rate_dps[i] = rate_[i].data();
      m.knots[i] = static_cast<unsigned>(output_[i].size());
      double lo = 0, hi = 0;
      m.has_blind[i] = blind_band_outputs(a, &lo, &hi) ? 1u : 0u;
      m.blind_low_output_dps[i] = real_of<R>(lo);
      m.blind_high_output_dps[i] = real_of<R>(hi);
    }
  }
  std::string c_definitions(const std::string& p) const override {
    const auto& m = this->model_data;
    std::string s;
    const char* axes[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      s += fmt::format("static const {} {}_output_dps_{}[{}] = {};\n", c_type<R>(), p, axes[i], output_[i].size(),
                       reals(output_[i].data(), output_[i].size()));
      s += fmt::format("static const {} {}_rate_dps_{}[{}] = {};\n", c_type<R>(), p, axes[i], rate_[i].size(),
                       reals(rate_[i].data(), rate_[i].size()));
    }
    return s + model_init(p, "table_model",
                          fmt::format("{{{0}, {1}, {{{2}_output_dps_x, {2}_output_dps_y, {2}_output_dps_z}}, "
                                      "{{{2}_rate_dps_x, {2}_rate_dps_y, {2}_rate_dps_z}}, {3}, {4}, {5}, {6}}}",
                                      reals(m.bias_dps, 3), reals(m.k, 9) + ", " + reals(m.k_inv, 9), p,
                                      uints(m.knots, 3), uints(m.has_blind, 3), reals(m.blind_low_output_dps, 3),
                                      reals(m.blind_high_output_dps, 3)));
  }
  std::string kernel() const override { return "table"; }
  std::size_t data_bytes() const override {
    std::size_t n = sizeof(this->model_data);
    for (int i = 0; i < 3; ++i) n += (output_[i].size() + rate_[i].size()) * sizeof(R);
    return n;
  }

 private:
  std::vector<R> output_[3], rate_[3];
};

// What the q31 table holds, so that its 64-bit interpolation cannot overflow: knots within the
// int32 output's range, and segments no steeper than this (a gyro's are near 1).
constexpr double kQ31LargestRateDps = 32768;
constexpr double kQ31LargestSlope = 1000;

class QTableForm final : public FixedCompensator<rt::q31::q_table_model> {
 public:
  QTableForm(const TableModel& model, double lsb) {
    model_data.raw = make_affine(Eigen::Matrix3d::Identity() / lsb, Eigen::Vector3d::Zero(), kInternalFractionBits);
    model_data.linear = make_affine(model.K_inv() / lsb, model.K_inv() * model.bias_dps(), kInternalFractionBits);
    const Eigen::Matrix3d& K = model.K();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        if (r != c && std::abs(K(r, c)) >= 1.0)
          throw Error("the q31 form of table holds cross-axis terms below 1 (|K_ij| < 1 off the diagonal)");
        model_data.cross[3 * r + c] = r == c ? 0 : round_to_i32(std::ldexp(K(r, c), 30), "a cross-axis term");
      }
    for (int i = 0; i < 3; ++i) {
      const AxisTable& a = model.axis(i);
      for (double v : a.output_dps) output_[i].push_back(round_to_i64(std::ldexp(v, kInternalFractionBits), "a knot"));
      for (double v : a.rate_dps) rate_[i].push_back(round_to_i64(std::ldexp(v, kInternalFractionBits), "a knot"));
      for (std::size_t k = 0; k < a.output_dps.size(); ++k)
        if (!(std::abs(a.output_dps[k]) <= kQ31LargestRateDps && std::abs(a.rate_dps[k]) <= kQ31LargestRateDps))
          throw Error(fmt::format("the q31 form of table holds knots within +-{:g} deg/s", kQ31LargestRateDps));
      for (std::size_t k = 1; k < output_[i].size(); ++k) {
        if (!(output_[i][k] > output_[i][k - 1]))
          throw Error(fmt::format("the table's knots of axis {} are closer than 2^-24 deg/s", i));
        const double slope = (a.rate_dps[k] - a.rate_dps[k - 1]) / (a.output_dps[k] - a.output_dps[k - 1]);
        if (!(slope <= kQ31LargestSlope))
          throw Error(
              fmt::format("the q31 form of table holds segments of slope up to {:g} (deg/s of rate per deg/s of "
                          "output); axis {} has {:.3g}",
                          kQ31LargestSlope, i, slope));
      }
      model_data.output[i] = output_[i].data();
      model_data.rate[i] = rate_[i].data();
      model_data.knots[i] = static_cast<unsigned>(output_[i].size());
      double lo = 0, hi = 0;
      model_data.has_blind[i] = blind_band_outputs(a, &lo, &hi) ? 1u : 0u;
      model_data.blind_low_output[i] = round_to_i64(std::ldexp(lo, kInternalFractionBits), "a blind band");
      model_data.blind_high_output[i] = round_to_i64(std::ldexp(hi, kInternalFractionBits), "a blind band");
    }
  }
  std::string c_definitions(const std::string& p) const override {
    std::string s;
    const char* axes[] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      s += fmt::format("static const int64_t {}_output_{}[{}] = {};\n", p, axes[i], output_[i].size(),
                       i64s(output_[i].data(), output_[i].size()));
      s += fmt::format("static const int64_t {}_rate_{}[{}] = {};\n", p, axes[i], rate_[i].size(),
                       i64s(rate_[i].data(), rate_[i].size()));
    }
    return s + model_init(
                   p, "q_table_model",
                   fmt::format("{{{0}, {1}, {2}, {{{3}_output_x, {3}_output_y, {3}_output_z}}, "
                               "{{{3}_rate_x, {3}_rate_y, {3}_rate_z}}, {4}, {5}, {6}, {7}}}",
                               affine_init(model_data.raw), affine_init(model_data.linear), i32s(model_data.cross, 9),
                               p, uints(model_data.knots, 3), uints(model_data.has_blind, 3),
                               i64s(model_data.blind_low_output, 3), i64s(model_data.blind_high_output, 3)));
  }
  std::string kernel() const override { return "q_table"; }
  std::size_t data_bytes() const override {
    std::size_t n = sizeof(model_data);
    for (int i = 0; i < 3; ++i) n += (output_[i].size() + rate_[i].size()) * sizeof(std::int64_t);
    return n;
  }

 private:
  std::vector<std::int64_t> output_[3], rate_[3];
};

// The outputs of the table's first and last knots.
ExportRange calibrated_range(const Model& model) {
  const auto& t = model_as<TableModel>(model);
  ExportRange r;
  for (int i = 0; i < 3; ++i) {
    r.low_dps[i] = t.axis(i).output_dps.front();
    r.high_dps[i] = t.axis(i).output_dps.back();
  }
  r.source = "the outputs of the table's first and last knots";
  return r;
}

// The middle of each blind band, at the bias on the other axes.
void more_golden_inputs(const Model& model, std::vector<Eigen::Vector3d>& v) {
  const auto& t = model_as<TableModel>(model);
  for (int i = 0; i < 3; ++i) {
    double lo = 0, hi = 0;
    if (!blind_band_outputs(t.axis(i), &lo, &hi)) continue;
    Eigen::Vector3d x = t.bias_dps();
    x[i] = 0.5 * (lo + hi);
    v.push_back(x);
  }
}

template <class M>
constexpr bool kTableOrder = in_order({offsetof(M, bias_dps), offsetof(M, k), offsetof(M, k_inv),
                                       offsetof(M, output_dps), offsetof(M, rate_dps), offsetof(M, knots),
                                       offsetof(M, has_blind), offsetof(M, blind_low_output_dps),
                                       offsetof(M, blind_high_output_dps)});
static_assert(kTableOrder<rt::f64::table_model> && kTableOrder<rt::f32::table_model>,
              "TableForm::c_definitions writes the fields of table_model in another order");
using QTable = rt::q31::q_table_model;
static_assert(in_order({offsetof(QTable, raw), offsetof(QTable, linear), offsetof(QTable, cross),
                        offsetof(QTable, output), offsetof(QTable, rate), offsetof(QTable, knots),
                        offsetof(QTable, has_blind), offsetof(QTable, blind_low_output),
                        offsetof(QTable, blind_high_output)}),
              "QTableForm::c_definitions writes the fields of q_table_model in another order");

}  // namespace

ExportType table_export_type() {
  return {.model = TableModel::kType,
          .make = make_form<TableForm, QTableForm, TableModel>,
          .calibrated_range = calibrated_range,
          .more_golden_inputs = more_golden_inputs,
          .zero_rate_output = [](const Model& m) { return model_as<TableModel>(m).bias_dps(); },
          .nonlinearity_note = " and its blind zone"};
}

}  // namespace gyrocal
