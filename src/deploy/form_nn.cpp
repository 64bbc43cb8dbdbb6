// The export of the network model: its layers with tanh (the kernel's own, or fixed point), the
// input and target scalings folded in (kernel sections nn and q_nn).
#include "gyrocal/models/nn.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

namespace {

void check_network(const Network& net) {
  for (int s : net.sizes())
    if (s > rt::f64::nn_max_units)
      throw Error(fmt::format("the network has a layer of {} units; exported networks hold up to {} per layer", s,
                              static_cast<int>(rt::f64::nn_max_units)));
}

template <class R>
class NnForm final : public RealCompensator<R, typename Rt<R>::NnModelData> {
 public:
  explicit NnForm(const NnModel& model) {
    const Network& net = model.network();
    check_network(net);
    auto& m = this->model_data;
    for (int s : net.sizes()) sizes_.push_back(static_cast<std::uint16_t>(s));
    // The runtime's order is the network's own: per layer W row-major, then the biases.
    for (Eigen::Index k = 0; k < net.parameters().size(); ++k) parameters_.push_back(real_of<R>(net.parameters()[k]));
    m.layers = static_cast<unsigned>(sizes_.size() - 1);
    m.sizes = sizes_.data();
    m.parameters = parameters_.data();
    const MinMaxScaling& in = model.input_scaling();
    const MinMaxScaling& out = model.target_scaling();
    for (int i = 0; i < 3; ++i) {
      m.input_min_dps[i] = real_of<R>(in.min[i]);
      m.input_range_dps[i] = real_of<R>(in.max[i] - in.min[i]);
      m.target_min_dps[i] = real_of<R>(out.min[i]);
      m.target_half_dps[i] = real_of<R>(0.5 * (out.max[i] - out.min[i]));
    }
  }
  std::string c_definitions(const std::string& p) const override {
    const auto& m = this->model_data;
    std::string s =
        fmt::format("static const uint16_t {}_sizes[{}] = {};\n", p, sizes_.size(),
                    c_list(sizes_.data(), sizes_.size(), [](std::uint16_t v) { return std::to_string(v); }));
    s += fmt::format("static const {} {}_parameters[{}] = {};\n", c_type<R>(), p, parameters_.size(),
                     reals(parameters_.data(), parameters_.size()));
    return s + model_init(p, "nn_model",
                          fmt::format("{{{}u, {}_sizes, {}_parameters, {}, {}, {}, {}}}", m.layers, p, p,
                                      reals(m.input_min_dps, 3), reals(m.input_range_dps, 3),
                                      reals(m.target_min_dps, 3), reals(m.target_half_dps, 3)));
  }
  std::string kernel() const override { return "nn"; }
  std::size_t data_bytes() const override {
    return sizeof(this->model_data) + sizes_.size() * sizeof(std::uint16_t) + parameters_.size() * sizeof(R);
  }

 private:
  std::vector<std::uint16_t> sizes_;
  std::vector<R> parameters_;
};

class QNnForm final : public FixedCompensator<rt::q31::q_nn_model> {
 public:
  QNnForm(const NnModel& model, double lsb) {
    const Network& net = model.network();
    check_network(net);
    for (int s : net.sizes()) sizes_.push_back(static_cast<std::uint16_t>(s));
    const Eigen::VectorXd& theta = net.parameters();
    for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
      const std::size_t n_in = sizes_[l], n_out = sizes_[l + 1];
      const std::size_t first = net.offsets()[l];
      double largest = 1e-300;
      for (std::size_t k = 0; k < n_in * n_out; ++k)
        largest = std::max(largest, std::abs(theta[static_cast<Eigen::Index>(first + k)]));
      const int shift = std::clamp(static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / largest))), 0, 40);
      if (shift < 8) throw Error("the q31 form of nn holds weights below 2^22");
      shift_.push_back(static_cast<std::uint8_t>(shift));
      for (std::size_t k = 0; k < n_in * n_out; ++k)
        weights_.push_back(round_to_i32(std::ldexp(theta[static_cast<Eigen::Index>(first + k)], shift), "a weight"));
      for (std::size_t k = 0; k < n_out; ++k) {
        const double b = theta[static_cast<Eigen::Index>(first + n_in * n_out + k)];
        if (!(std::abs(b) < 1e6)) throw Error("the q31 form of nn holds biases below 1e6");
        biases_.push_back(round_to_i64(std::ldexp(b, 32), "a bias"));
      }
    }
    model_data.layers = static_cast<unsigned>(sizes_.size() - 1);
    model_data.sizes = sizes_.data();
    model_data.weights = weights_.data();
    model_data.biases = biases_.data();
    model_data.shift = shift_.data();
    // u = counts 2 / (range lsb) - (2 min / range + 1), in Q31.
    const MinMaxScaling& in = model.input_scaling();
    double largest_gain = 1e-300;
    for (int i = 0; i < 3; ++i) {
      const double range = in.max[i] - in.min[i];
      if (range > 0) largest_gain = std::max(largest_gain, 2.0 / (range * lsb));
    }
    const int input_shift = std::clamp(
        static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / (largest_gain * std::ldexp(1.0, 31))))), 1, 40);
    model_data.input_shift = static_cast<unsigned>(input_shift);
    for (int i = 0; i < 3; ++i) {
      const double range = in.max[i] - in.min[i];
      model_data.input_gain[i] =
          range > 0 ? round_to_i32(std::ldexp(2.0 / (range * lsb), 31 + input_shift), "an input gain") : 0;
      model_data.input_offset[i] =
          range > 0 ? round_to_i64(std::ldexp(2.0 * in.min[i] / range + 1.0, 31), "an input offset") : 0;
    }
    // rate_Q16 = round((min 2^(16+ts) + (y+1)_Q28 half 2^(ts-12)) / 2^ts)
    const MinMaxScaling& out = model.target_scaling();
    double largest_half = 1e-300, largest_min = 1e-300;
    for (int i = 0; i < 3; ++i) {
      largest_half = std::max(largest_half, 0.5 * std::abs(out.max[i] - out.min[i]));
      largest_min = std::max(largest_min, std::abs(out.min[i]));
    }
    int ts = static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / largest_half))) + 12;
    ts = std::min(ts, static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 60) / largest_min))) - 16);
    if (ts < 13) throw Error("the q31 form of nn holds target ranges below 2^30 deg/s");
    ts = std::min(ts, 50);
    model_data.target_shift = static_cast<unsigned>(ts);
    for (int i = 0; i < 3; ++i) {
      model_data.target_min[i] = round_to_i64(std::ldexp(out.min[i], 16 + ts), "a target minimum");
      model_data.target_half[i] = round_to_i32(std::ldexp(0.5 * (out.max[i] - out.min[i]), ts - 12), "a target range");
    }
  }
  std::string c_definitions(const std::string& p) const override {
    std::string s =
        fmt::format("static const uint16_t {}_sizes[{}] = {};\n", p, sizes_.size(),
                    c_list(sizes_.data(), sizes_.size(), [](std::uint16_t v) { return std::to_string(v); }));
    s += fmt::format("static const int32_t {}_weights[{}] = {};\n", p, weights_.size(),
                     i32s(weights_.data(), weights_.size()));
    s += fmt::format("static const int64_t {}_biases[{}] = {};\n", p, biases_.size(),
                     i64s(biases_.data(), biases_.size()));
    s += fmt::format("static const uint8_t {}_shift[{}] = {};\n", p, shift_.size(),
                     c_list(shift_.data(), shift_.size(), [](std::uint8_t v) { return std::to_string(v); }));
    return s + model_init(
                   p, "q_nn_model",
                   fmt::format("{{{0}u, {1}_sizes, {1}_weights, {1}_biases, {1}_shift, {2}, {3}, {4}u, {5}, {6}, "
                               "{7}u}}",
                               model_data.layers, p, i32s(model_data.input_gain, 3), i64s(model_data.input_offset, 3),
                               model_data.input_shift, i64s(model_data.target_min, 3), i32s(model_data.target_half, 3),
                               model_data.target_shift));
  }
  std::string kernel() const override { return "q_nn"; }
  std::size_t data_bytes() const override {
    return sizeof(model_data) + sizes_.size() * 2 + weights_.size() * 4 + biases_.size() * 8 + shift_.size();
  }

 private:
  std::vector<std::uint16_t> sizes_;
  std::vector<std::int32_t> weights_;
  std::vector<std::int64_t> biases_;
  std::vector<std::uint8_t> shift_;
};

// The raw outputs the network was trained on: its input scaling.
ExportRange calibrated_range(const Model& model) {
  const auto& n = model_as<NnModel>(model);
  ExportRange r;
  r.low_dps = n.input_scaling().min;
  r.high_dps = n.input_scaling().max;
  r.source = "the raw outputs the network was trained on (its input scaling)";
  return r;
}

// The training's best epoch and its errors.
std::vector<std::string> fit_lines(const Model& model) {
  const TrainSummary& t = model_as<NnModel>(model).training;
  std::vector<std::string> lines;
  const auto best =
      std::find_if(t.epochs.begin(), t.epochs.end(), [&t](const EpochRecord& e) { return e.epoch == t.best_epoch; });
  if (best != t.epochs.end())
    lines.push_back(
        fmt::format("training: best epoch {}, MSE (scaled targets) train {:.4g}, validation {:.4g}, "
                    "test {:.4g}",
                    t.best_epoch, best->train_mse, best->val_mse, best->test_mse));
  return lines;
}

// The tanh's error, as gyrocal's tests measure it (tests/unit/deploy/test_export.cpp).
std::vector<std::string> accuracy_notes(Numeric numeric) {
  // "2e-7", not "2e-07"
  const auto text = [](double v) {
    std::string s = fmt::format("{:g}", v);
    if (const std::size_t at = s.find("e-0"); at != std::string::npos) s.erase(at + 2, 1);
    return s;
  };
  if (numeric == Numeric::q31)
    return {fmt::format("tanh: fixed point, error below {} (measured by gyrocal's tests)", text(kTanhMaxErrorQ31))};
  return {fmt::format("tanh: this header's own, maximum error {} (measured by gyrocal's tests)",
                      text(numeric == Numeric::f64 ? kTanhMaxErrorF64 : kTanhMaxErrorF32))};
}

template <class M>
constexpr bool kNnOrder = in_order({offsetof(M, layers), offsetof(M, sizes), offsetof(M, parameters),
                                    offsetof(M, input_min_dps), offsetof(M, input_range_dps),
                                    offsetof(M, target_min_dps), offsetof(M, target_half_dps)});
static_assert(kNnOrder<rt::f64::nn_model> && kNnOrder<rt::f32::nn_model>,
              "NnForm::c_definitions writes the fields of nn_model in another order");
using QNn = rt::q31::q_nn_model;
static_assert(in_order({offsetof(QNn, layers), offsetof(QNn, sizes), offsetof(QNn, weights), offsetof(QNn, biases),
                        offsetof(QNn, shift), offsetof(QNn, input_gain), offsetof(QNn, input_offset),
                        offsetof(QNn, input_shift), offsetof(QNn, target_min), offsetof(QNn, target_half),
                        offsetof(QNn, target_shift)}),
              "QNnForm::c_definitions writes the fields of q_nn_model in another order");

}  // namespace

ExportType nn_export_type() {
  return {.model = NnModel::kType,
          .make = make_form<NnForm, QNnForm, NnModel>,
          .calibrated_range = calibrated_range,
          .fit_lines = fit_lines,
          .accuracy_notes = accuracy_notes,
          .nonlinearity_note = " (the whole network)"};
}

}  // namespace gyrocal
