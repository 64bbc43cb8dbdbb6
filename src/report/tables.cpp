#include "gyrocal/report/tables.hpp"

#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"

namespace gyrocal {

std::string validation_tables(const PlateauTable& plateaus,
                              const std::vector<NamedModel>& models,
                              const std::vector<ValidationRow>& rows) {
  const std::size_t n = plateaus.rows.size();
  std::string s;
  s += "Table 2: mean raw output of each validation plateau (deg/s)\n";
  s += fmt::format("  {:>5} {:>4} {:>10} {:>10} {:>10} {:>10}\n", "group", "axis", "rate_dps", "raw_x", "raw_y",
                   "raw_z");
  for (std::size_t k = 0; k < n; ++k) {
    const Plateau& p = plateaus.rows[k];
    s += fmt::format("  {:>5} {:>4} {:>10.3f} {:>10.4f} {:>10.4f} {:>10.4f}\n", k + 1, axis_letter(p.axis), p.rate_dps,
                     p.raw_dps[0], p.raw_dps[1], p.raw_dps[2]);
  }
  auto by_model = [&](const std::string& title, auto value) {
    s += title;
    s += fmt::format("  {:>5} {:>10}", "group", "rate_dps");
    for (const NamedModel& m : models) s += fmt::format(" {:>12}", m.name.substr(0, 12));
    s += "\n";
    for (std::size_t k = 0; k < n; ++k) {
      s += fmt::format("  {:>5} {:>10.3f}", k + 1, plateaus.rows[k].rate_dps);
      for (std::size_t j = 0; j < models.size(); ++j) s += fmt::format(" {:>12.4f}", value(rows[j * n + k]));
      s += "\n";
    }
  };
  by_model("Table 3: compensated output on the rotated axis (deg/s)\n",
           [](const ValidationRow& r) { return r.compensated_dps[r.axis]; });
  by_model("Table 4: absolute error on the rotated axis (deg/s)\n",
           [](const ValidationRow& r) { return r.abs_error_dps; });
  return s;
}

std::string band_table(const std::vector<BandError>& bands, double low_band_dps) {
  std::string s =
      fmt::format("Mean absolute error on the rotated axis (deg/s): low band |rate| <= {:g} deg/s, high band above\n",
                  low_band_dps);
  s += fmt::format("  {:<12} {:>10} {:>10}\n", "model", "low_band", "high_band");
  for (const BandError& b : bands)
    s += fmt::format("  {:<12} {:>10.4f} {:>10.4f}\n", b.model.substr(0, 12), b.low_dps, b.high_dps);
  for (std::size_t k = 1; k < bands.size(); ++k) {
    auto ratio = [](double a, double b) { return b > 0 ? fmt::format("{:.2f}", a / b) : std::string("-"); };
    s += fmt::format("  {} / {}: low band {}, high band {} (above 1: {} is the more accurate)\n", bands[0].model,
                     bands[k].model, ratio(bands[0].low_dps, bands[k].low_dps),
                     ratio(bands[0].high_dps, bands[k].high_dps), bands[k].model);
  }
  return s;
}

std::string means_table(const PlateauTable& plateaus, int axis) {
  std::string s =
      fmt::format("  {:>9} {:>6} {:>10} {:>10} {:>10} {:>8}\n", "rate_dps", "n", "x_dps", "y_dps", "z_dps", "sd_dps");
  for (const Plateau& p : plateaus.rows) {
    if (p.axis != axis) continue;
    s += fmt::format("  {:>9g} {:>6} {:>10.4f} {:>10.4f} {:>10.4f} {:>8.4f}\n", p.rate_dps, p.n, p.raw_dps[0],
                     p.raw_dps[1], p.raw_dps[2], p.raw_sd_dps[axis]);
  }
  return s;
}

}  // namespace gyrocal
