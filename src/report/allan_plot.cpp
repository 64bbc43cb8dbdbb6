#include "gyrocal/report/allan_plot.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/report/gnuplot.hpp"

namespace gyrocal {

namespace {

// The fitted model where it explains the curve (from fit_from_tau_s to fit_to_tau_s), at 64
// log-spaced taus: outside that stretch the fit says nothing, and the plot draws nothing.
std::string model_points(const AllanColumn& c) {
  const NoiseTerms& t = c.terms;
  std::string s;
  if (!(t.fit_from_tau_s > 0 && t.fit_to_tau_s >= t.fit_from_tau_s)) return s;
  const double a = std::log(t.fit_from_tau_s), b = std::log(t.fit_to_tau_s);
  for (int k = 0; k <= 63; ++k) {
    const double tau = std::exp(a + (b - a) * k / 63.0);
    s += fmt::format("{:.9g} {:.9g}\n", tau, t.model_dev(tau));
  }
  return s;
}

}  // namespace

std::string write_allan_plot(const std::vector<AllanColumn>& columns, const std::string& png) {
  std::string base = png;
  if (base.size() > 4 && base.substr(base.size() - 4) == ".png") base.resize(base.size() - 4);
  // Per column two blocks: the curve, then the model over the stretch it explains.
  std::string dat;
  for (const AllanColumn& c : columns) {
    dat += "# " + c.name + ": tau_s adev adev_low adev_high\n";
    for (const AllanPoint& p : c.adev)
      dat += fmt::format("{:.9g} {:.9g} {:.9g} {:.9g}\n", p.tau_s, p.dev, p.dev_low, p.dev_high);
    const std::string model = model_points(c);
    dat += "\n\n# " + c.name + ": the fitted model, tau_s adev, where it explains the curve\n" +
           (model.empty() ? std::string("nan nan\n") : model);
    dat += "\n\n";
  }
  std::vector<std::size_t> gyro, accel;
  for (std::size_t i = 0; i < columns.size(); ++i) (columns[i].accelerometer ? accel : gyro).push_back(i);
  GnuplotFiles files;
  files.data = {{base + ".dat", std::move(dat)}};
  files.pngs = {png};
  files.script_path = base + ".gp";
  const auto script = [&](const PlotFileName& name) {
    const bool both = !gyro.empty() && !accel.empty();
    std::string gp = fmt::format(
        "# gnuplot script written by gyrocal allan\nset terminal pngcairo size {},750\nset output {}\n"
        "set logscale xy\nset format y '10^{{%L}}'\nset format x '10^{{%L}}'\nset grid xtics ytics mxtics mytics\n"
        "set xlabel 'cluster time tau (s)'\nset key bottom left\n",
        both ? 1600 : 1000, name(png));
    if (both)
      gp +=
          "set multiplot layout 1,2 title 'Allan deviation: points with 1 sigma intervals, lines the fitted noise "
          "model where it explains the curve'\n";
    else
      gp +=
          "set title 'Allan deviation: points with 1 sigma intervals, lines the fitted noise model where it "
          "explains the curve'\n";
    const char* colours[] = {"#0072bd", "#d95319", "#77ac30", "#7e2f8e", "#edb120", "#4dbeee"};
    for (const std::vector<std::size_t>* panel : {&gyro, &accel}) {
      if (panel->empty()) continue;
      const bool is_accel = panel == &accel;
      gp += fmt::format("set ylabel 'overlapping Allan deviation ({})'\n", is_accel ? "m/s^2" : "deg/s");
      if (both) gp += fmt::format("set title '{}'\n", is_accel ? "accelerometer" : "gyro");
      gp += "plot ";
      for (std::size_t k = 0; k < panel->size(); ++k) {
        const std::size_t i = (*panel)[k];
        const char* colour = colours[i % 6];
        gp += fmt::format(
            "{}{} index {} using 1:2:3:4 with yerrorbars pt 7 ps 0.8 lc rgb '{}' title {} noenhanced, "
            "'' index {} using 1:2 with lines dt 2 lw 2 lc rgb '{}' notitle",
            k ? ", " : "", name(files.data[0].first), 2 * i, colour, gnuplot_string(columns[i].name), 2 * i + 1,
            colour);
      }
      gp += "\n";
    }
    if (both) gp += "unset multiplot\n";
    return gp;
  };
  return plot_with_gnuplot(files, script);
}

}  // namespace gyrocal
