#include "gyrocal/report/tables.hpp"

#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/text_table.hpp"

namespace gyrocal {

std::string validation_tables(const PlateauTable& plateaus,
                              const std::vector<NamedModel>& models,
                              const std::vector<ValidationRow>& rows) {
  const std::size_t n = plateaus.rows.size();
  TextTable raw{{"group", "axis", "rate_dps", "raw_x", "raw_y", "raw_z"}, {}, {5, 4, 10, 10, 10, 10}};
  for (std::size_t k = 0; k < n; ++k) {
    const Plateau& p = plateaus.rows[k];
    raw.rows.push_back({fmt::format("{}", k + 1), axis_name(p.axis), fmt::format("{:.3f}", p.rate_dps),
                        fmt::format("{:.4f}", p.raw_dps[0]), fmt::format("{:.4f}", p.raw_dps[1]),
                        fmt::format("{:.4f}", p.raw_dps[2])});
  }
  std::string s = "Table 2: mean raw output of each validation plateau (deg/s)\n" + raw.text();
  auto by_model = [&](const std::string& title, auto value) {
    TextTable t{{"group", "rate_dps"}, {}, {5, 10}};
    for (const NamedModel& m : models) {
      t.head.push_back(m.name.substr(0, 12));
      t.min_width.push_back(12);
    }
    for (std::size_t k = 0; k < n; ++k) {
      std::vector<std::string> row = {fmt::format("{}", k + 1), fmt::format("{:.3f}", plateaus.rows[k].rate_dps)};
      for (std::size_t j = 0; j < models.size(); ++j) row.push_back(fmt::format("{:.4f}", value(rows[j * n + k])));
      t.rows.push_back(std::move(row));
    }
    s += title + t.text();
  };
  by_model("Table 3: compensated output on the rotated axis (deg/s)\n",
           [](const ValidationRow& r) { return r.compensated_dps[r.axis]; });
  by_model("Table 4: absolute error on the rotated axis (deg/s)\n",
           [](const ValidationRow& r) { return r.abs_error_dps; });
  return s;
}

std::string band_table(const std::vector<BandError>& bands, double low_band_dps) {
  TextTable t{{"model", "low_band", "high_band"}, {}, {12, 10, 10}, {true}};
  for (const BandError& b : bands)
    t.rows.push_back({b.model.substr(0, 12), fmt::format("{:.4f}", b.low_dps), fmt::format("{:.4f}", b.high_dps)});
  std::string s =
      fmt::format("Mean absolute error on the rotated axis (deg/s): low band |rate| <= {:g} deg/s, high band above\n",
                  low_band_dps) +
      t.text();
  for (std::size_t k = 1; k < bands.size(); ++k) {
    auto ratio = [](double a, double b) { return b > 0 ? fmt::format("{:.2f}", a / b) : std::string("-"); };
    s += fmt::format("  {} / {}: low band {}, high band {} (above 1: {} is the more accurate)\n", bands[0].model,
                     bands[k].model, ratio(bands[0].low_dps, bands[k].low_dps),
                     ratio(bands[0].high_dps, bands[k].high_dps), bands[k].model);
  }
  return s;
}

std::string means_table(const PlateauTable& plateaus, int axis) {
  TextTable t{{"rate_dps", "n", "x_dps", "y_dps", "z_dps", "sd_dps"}, {}, {9, 6, 10, 10, 10, 8}};
  for (const Plateau& p : plateaus.rows) {
    if (p.axis != axis) continue;
    t.rows.push_back({fmt::format("{:g}", p.rate_dps), fmt::format("{}", p.n), fmt::format("{:.4f}", p.raw_dps[0]),
                      fmt::format("{:.4f}", p.raw_dps[1]), fmt::format("{:.4f}", p.raw_dps[2]),
                      fmt::format("{:.4f}", p.raw_sd_dps[axis])});
  }
  return t.text();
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

}  // namespace gyrocal
