#include "gyrocal/models/table.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/runtime/runtime.hpp"

namespace gyrocal {

struct TableModel::Kernel {
  std::array<std::vector<double>, 3> output, rate;
  runtime::f64::table_model m{};
};

TableModel::TableModel(const Eigen::Vector3d& b, const Eigen::Matrix3d& K, std::array<AxisTable, 3> axes)
    : bias_dps_(b), K_(K), axes_(std::move(axes)) {
  K_inv_ = K_.fullPivLu().inverse();
  for (const AxisTable& a : axes_) {
    if (a.output_dps.size() < 2 || a.output_dps.size() != a.rate_dps.size())
      throw Error("a calibration table needs two or more (output, rate) knots per axis");
    for (std::size_t k = 1; k < a.output_dps.size(); ++k)
      if (!(a.output_dps[k] > a.output_dps[k - 1]) || !(a.rate_dps[k] >= a.rate_dps[k - 1]))
        throw Error("a calibration table must increase in output and never decrease in rate");
  }
  auto k = std::make_shared<Kernel>();
  for (int i = 0; i < 3; ++i) {
    const AxisTable& a = axes_[static_cast<std::size_t>(i)];
    k->m.bias_dps[i] = bias_dps_[i];
    for (int j = 0; j < 3; ++j) {
      k->m.k[3 * i + j] = K_(i, j);
      k->m.k_inv[3 * i + j] = K_inv_(i, j);
    }
    k->output[static_cast<std::size_t>(i)] = a.output_dps;
    k->rate[static_cast<std::size_t>(i)] = a.rate_dps;
    k->m.output_dps[i] = k->output[static_cast<std::size_t>(i)].data();
    k->m.rate_dps[i] = k->rate[static_cast<std::size_t>(i)].data();
    k->m.knots[i] = static_cast<unsigned>(a.output_dps.size());
    k->m.has_blind[i] = blind_band_outputs(a, &k->m.blind_low_output_dps[i], &k->m.blind_high_output_dps[i]) ? 1u : 0u;
  }
  kernel_ = std::move(k);
}

std::size_t TableModel::parameter_count() const {
  std::size_t n = 12;
  for (const AxisTable& a : axes_) n += 2 * a.output_dps.size();
  return n;
}

bool blind_band_outputs(const AxisTable& a, double* low, double* high) {
  if (a.blind_band_dps <= 0) return false;
  const auto first = std::find(a.rate_dps.begin(), a.rate_dps.end(), 0.0);
  if (first == a.rate_dps.end()) return false;
  const auto last = std::find_if(first, a.rate_dps.end(), [](double r) { return r != 0.0; }) - 1;
  *low = a.output_dps[static_cast<std::size_t>(first - a.rate_dps.begin())];
  *high = a.output_dps[static_cast<std::size_t>(last - a.rate_dps.begin())];
  return true;
}

bool TableModel::blind(int i, double y) const {
  const auto& m = kernel_->m;
  return m.has_blind[i] != 0u && y >= m.blind_low_output_dps[i] && y <= m.blind_high_output_dps[i];
}

bool TableModel::reports_blind() const {
  return std::any_of(axes_.begin(), axes_.end(), [](const AxisTable& a) { return a.blind_band_dps > 0; });
}

Eigen::Vector3d TableModel::rate_dps(const Eigen::Vector3d& raw) const { return solve(raw, nullptr); }

unsigned TableModel::blind_axes(const Eigen::Vector3d& raw) const {
  unsigned flags = 0;
  solve(raw, &flags);
  return flags;
}

void TableModel::rate_dps_batch_flagged(
    const double* const in[3], double* const out[3], unsigned* blind, std::size_t n, unsigned) const {
  for (std::size_t r = 0; r < n; ++r) {
    blind[r] = 0;
    const Eigen::Vector3d w = solve({in[0][r], in[1][r], in[2][r]}, &blind[r]);
    for (int i = 0; i < 3; ++i) out[i][r] = w[i];
  }
}

Eigen::Vector3d TableModel::solve(const Eigen::Vector3d& raw, unsigned* blind_flags) const {
  // The cross-axis terms need the other axes' rates: from the linear inverse, each axis through
  // its table with the others' contributions removed, four passes (the cross terms being
  // percent-level); the blind flags are those of the last pass.
  Eigen::Vector3d w;
  const unsigned flags = runtime::f64::table(&kernel_->m, raw.data(), w.data());
  if (blind_flags) *blind_flags |= flags & (runtime::kBlindX | runtime::kBlindY | runtime::kBlindZ);
  return w;
}

Json TableModel::to_json() const {
  Json axes = Json::array();
  for (const AxisTable& a : axes_)
    axes.push_back({{"output_dps", a.output_dps},
                    {"rate_dps", a.rate_dps},
                    {"blind_low_dps", a.blind_low_dps},
                    {"blind_high_dps", a.blind_high_dps},
                    {"blind_band_dps", a.blind_band_dps}});
  return {{"format", format_tag("model", 1)},
          {"type", kType},
          {"bias_dps", gyrocal::to_json(bias_dps_)},
          {"K", gyrocal::to_json(K_)},
          {"axes", axes}};
}

std::string TableModel::summary() const {
  std::string s =
      fmt::format("calibration tables with the linear model's cross-axis terms ({} parameters)\n", parameter_count());
  for (int i = 0; i < 3; ++i) {
    const AxisTable& a = axes_[static_cast<std::size_t>(i)];
    s += fmt::format("  {}: {} knots from {:+g} to {:+g} deg/s", axis_letter(i), a.rate_dps.size(), a.rate_dps.front(),
                     a.rate_dps.back());
    if (a.blind_band_dps > 0)
      s +=
          fmt::format("; blind from {:+g} to {:+g} deg/s: outputs within {:.3f} deg/s of the zero-rate output map to 0",
                      a.blind_low_dps, a.blind_high_dps, a.blind_band_dps);
    s += "\n";
  }
  return s;
}

std::unique_ptr<Model> TableModel::read(const Json& doc, const std::string& source) {
  const JsonObject o(doc, source);
  const Json& axes = o.array("axes");
  if (axes.size() != 3) o.fail("axes", "3 axis tables");
  std::array<AxisTable, 3> tables;
  for (std::size_t i = 0; i < 3; ++i) {
    const JsonObject a(axes[i], source, "axes[" + std::to_string(i) + "]");
    tables[i].output_dps = a.numbers("output_dps");
    tables[i].rate_dps = a.numbers("rate_dps");
    if (tables[i].output_dps.size() != tables[i].rate_dps.size() || tables[i].output_dps.size() < 2)
      a.fail("rate_dps", "as many knots as output_dps, at least 2");
    if (std::find(tables[i].rate_dps.begin(), tables[i].rate_dps.end(), 0.0) == tables[i].rate_dps.end())
      a.fail("rate_dps", "a knot at 0 deg/s");
    tables[i].blind_low_dps = a.number("blind_low_dps");
    tables[i].blind_high_dps = a.number("blind_high_dps");
    tables[i].blind_band_dps = a.non_negative_or("blind_band_dps", 0);
  }
  const Eigen::Matrix3d K = o.matrix3("K");
  require_invertible(K, source, "K");
  try {
    return std::make_unique<TableModel>(o.vector3("bias_dps"), K, tables);
  } catch (const Error& e) {
    throw_at(source, 0, std::string("axes: ") + e.what());
  }
}

TableModel fit_table(const PlateauTable& means) {
  const LinearModel linear = fit_linear(means);  // refuses what cannot determine K
  const Eigen::Matrix3d& K = linear.K();
  const Eigen::Vector3d& b = linear.bias_dps();
  std::array<AxisTable, 3> tables;
  for (int i = 0; i < 3; ++i) {
    struct Point {
      double rate, output, sd;
      bool sensed;
    };
    std::vector<Point> points;
    for (const Plateau& p : means.rows) {
      const bool zero = p.true_dps.cwiseAbs().maxCoeff() < 1e-9;
      if (!zero && p.axis != i) continue;
      double y = p.raw_dps[i];
      for (int j = 0; j < 3; ++j)
        if (j != i) y -= K(i, j) * p.true_dps[j];
      const double r = zero ? 0.0 : p.true_dps[i];
      const double expected = K(i, i) * r;
      const bool sensed = zero || within_fraction(y - b[i], expected, 0.5);
      points.push_back({r, y, p.raw_sd_dps[i], sensed});
    }
    AxisTable& t = tables[static_cast<std::size_t>(i)];
    // The blind zone: the largest rates on each side that the gyro does not sense.
    double zero_sd = 0, zero_out = 0;
    int zeros = 0;
    for (const Point& p : points) {
      if (!p.sensed) {
        if (p.rate > 0)
          t.blind_high_dps = std::max(t.blind_high_dps, p.rate);
        else
          t.blind_low_dps = std::min(t.blind_low_dps, p.rate);
      }
      if (p.rate == 0) zero_sd += p.sd, zero_out += p.output, ++zeros;
    }
    if (zeros == 0)
      throw_at(means.label(), 0,
               fmt::format("the table model needs a zero-rate plateau for the {} axis", axis_letter(i)));
    zero_out /= zeros;
    const bool has_blind = t.blind_high_dps > 0 || t.blind_low_dps < 0;
    if (has_blind) t.blind_band_dps = 3.0 * zero_sd / zeros;
    // Knots: one at zero rate, and the sensed points outside the blind zone, by rate.
    std::vector<std::pair<double, double>> knots = {{0.0, zero_out}};
    for (const Point& p : points)
      if (p.rate != 0 && p.sensed && (p.rate > t.blind_high_dps || p.rate < t.blind_low_dps))
        knots.emplace_back(p.rate, p.output);
    std::sort(knots.begin(), knots.end());
    // Pool adjacent violators: blocks whose output does not increase are averaged (rate and output).
    std::vector<std::array<double, 3>> blocks;  // rate sum, output sum, count
    for (const auto& [r, y] : knots) {
      blocks.push_back({r, y, 1});
      while (blocks.size() > 1 &&
             blocks.back()[1] / blocks.back()[2] <= blocks[blocks.size() - 2][1] / blocks[blocks.size() - 2][2]) {
        auto last = blocks.back();
        blocks.pop_back();
        for (int c = 0; c < 3; ++c) blocks.back()[static_cast<std::size_t>(c)] += last[static_cast<std::size_t>(c)];
      }
    }
    for (const auto& blk : blocks) {
      t.rate_dps.push_back(blk[0] / blk[2]);
      t.output_dps.push_back(blk[1] / blk[2]);
    }
    // The blind band around the zero knot maps to zero rate: split the zero knot in two.
    if (has_blind) {
      const auto z = std::find(t.rate_dps.begin(), t.rate_dps.end(), 0.0) - t.rate_dps.begin();
      if (z < static_cast<long>(t.rate_dps.size()) && t.rate_dps[static_cast<std::size_t>(z)] == 0.0) {
        const double y0 = t.output_dps[static_cast<std::size_t>(z)];
        const double lo = z > 0 ? t.output_dps[static_cast<std::size_t>(z - 1)] : -INFINITY;
        const double hi =
            z + 1 < static_cast<long>(t.output_dps.size()) ? t.output_dps[static_cast<std::size_t>(z + 1)] : INFINITY;
        const double band = std::min({t.blind_band_dps, 0.5 * (y0 - lo), 0.5 * (hi - y0)});
        t.blind_band_dps = band;
        t.output_dps[static_cast<std::size_t>(z)] = y0 + band;
        t.output_dps.insert(t.output_dps.begin() + z, y0 - band);
        t.rate_dps.insert(t.rate_dps.begin() + z, 0.0);
      }
    }
    if (t.output_dps.size() < 3)
      throw_at(
          means.label(), 0,
          fmt::format("the table model needs sensed plateaus on both sides of zero for the {} axis", axis_letter(i)));
  }
  return TableModel(b, K, tables);
}

ModelType table_model_type() {
  return plain_model_type<TableModel>(
      TableModel::kType, "per-axis monotone piecewise-linear inverse of the calibration curve, blind zone mapped to 0",
      fit_table);
}

}  // namespace gyrocal
