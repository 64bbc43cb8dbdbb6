#include "gyrocal/report/thermal_plot.hpp"

#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/json.hpp"
#include "gyrocal/report/gnuplot.hpp"

namespace gyrocal {

namespace {

// Blocks of 10 s means: heating (index 0), cooling (1), steady (2): lagged temperature, x, y, z.
std::string session_points(const ThermalSeries& s, const ThermalCorrection& c) {
  const std::vector<double> temps = lagged_temperatures(s, c.lag_s);
  std::string blocks[3];
  std::size_t k = 0;
  while (k < s.size()) {
    const std::size_t first = k;
    double w = 0, temp = 0, g[3] = {0, 0, 0};
    while (k < s.size() && s.t_s[k] - s.t_s[first] < 10.0) {
      w += s.samples[k];
      temp += s.samples[k] * temps[k];
      for (std::size_t i = 0; i < 3; ++i) g[i] += s.samples[k] * s.raw_dps[i][k];
      ++k;
    }
    // Heating or cooling by the sensor's own reading over the 10 s, steady below 0.05 deg C/min.
    const double dt = s.t_s[k - 1] - s.t_s[first];
    const double slope = dt > 0 ? (s.temp_c[k - 1] - s.temp_c[first]) / dt * 60.0 : 0.0;
    const int block = slope > 0.05 ? 0 : slope < -0.05 ? 1 : 2;
    blocks[block] += fmt::format("{:.6f} {:.7f} {:.7f} {:.7f}\n", temp / w, g[0] / w, g[1] / w, g[2] / w);
  }
  std::string out;
  for (std::string& b : blocks) out += (b.empty() ? std::string("nan nan nan nan\n") : b) + "\n\n";
  return out;
}

// The model's bias over its range and the band: T, then per axis p - band, p, p + band.
std::string curve_points(const ThermalModel& m) {
  const ThermalCorrection& c = m.correction();
  Eigen::Vector3d band = Eigen::Vector3d::Zero();
  if (m.fit_record.contains("residual_drift_rms_dps") && m.fit_record["residual_drift_rms_dps"].is_array())
    for (int i = 0; i < 3; ++i)
      band[i] = 2.0 * m.fit_record["residual_drift_rms_dps"][static_cast<std::size_t>(i)].get<double>();
  std::string out;
  for (int k = 0; k <= 200; ++k) {
    const double t = c.tmin_c + (c.tmax_c - c.tmin_c) * k / 200.0;
    const Eigen::Vector3d p = c.bias_dps(t);
    out += fmt::format("{:.6f}", t);
    for (int i = 0; i < 3; ++i) out += fmt::format(" {:.7f} {:.7f} {:.7f}", p[i] - band[i], p[i], p[i] + band[i]);
    out += "\n";
  }
  return out;
}

}  // namespace

std::string write_thermal_plot(const ThermalSeries& s, const ThermalModel& m, const std::string& png) {
  std::string base = png;
  if (base.size() > 4 && base.substr(base.size() - 4) == ".png") base.resize(base.size() - 4);
  GnuplotFiles files;
  files.data = {{base + ".dat", session_points(s, m.correction())}, {base + "-model.dat", curve_points(m)}};
  files.pngs = {png};
  files.script_path = base + ".gp";
  const bool lag = m.correction().lag_s > 0;
  const auto script = [&](const PlotFileName& name) {
    std::string gp = fmt::format(
        "# gnuplot script written by gyrocal validate --thermal\nset terminal pngcairo size 1500,600\nset output {}\n"
        "set grid\nset key top left\nset xlabel '{}'\nset ylabel 'raw output at rest (deg/s)'\n"
        "set multiplot layout 1,3 title 'Bias against temperature: 10 s means, and the model with twice its "
        "residual RMS'\n",
        name(png), lag ? "temperature through the model lag (deg C)" : "temperature (deg C)");
    for (int i = 0; i < 3; ++i) {
      const std::string data = name(files.data[0].first), curve = name(files.data[1].first);
      gp += fmt::format(
          "set title '{} axis'\nplot {} using 1:{}:{} with filledcurves lc rgb '#dddddd' title 'model +- 2 RMS', "
          "'' using 1:{} with lines lw 2 lc rgb '#000000' title 'model', "
          "{} index 0 using 1:{} with points pt 7 ps 0.4 lc rgb '#d95319' title 'heating', "
          "'' index 1 using 1:{} with points pt 7 ps 0.4 lc rgb '#0072bd' title 'cooling', "
          "'' index 2 using 1:{} with points pt 7 ps 0.4 lc rgb '#77ac30' title 'steady'\n",
          "xyz"[i], curve, 2 + 3 * i, 4 + 3 * i, 3 + 3 * i, data, 2 + i, 2 + i, 2 + i);
    }
    gp += "unset multiplot\n";
    return gp;
  };
  return plot_with_gnuplot(files, script);
}

}  // namespace gyrocal
