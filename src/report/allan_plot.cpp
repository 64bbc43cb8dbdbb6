#include "gyrocal/report/allan_plot.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "gyrocal/report/gnuplot.hpp"

namespace gyrocal {

std::string write_allan_plot(const std::vector<AllanColumn>& columns, const std::string& png) {
  std::string base = png;
  if (base.size() > 4 && base.substr(base.size() - 4) == ".png") base.resize(base.size() - 4);
  std::string dat;
  for (const AllanColumn& c : columns) {
    dat += "# " + c.name + ": tau_s adev adev_low adev_high model\n";
    for (const AllanPoint& p : c.adev)
      dat += fmt::format("{:.9g} {:.9g} {:.9g} {:.9g} {:.9g}\n", p.tau_s, p.dev, p.dev_low, p.dev_high,
                         c.terms.model_dev(p.tau_s));
    dat += "\n\n";
  }
  const bool mixed =
      std::any_of(columns.begin(), columns.end(), [](const AllanColumn& c) { return c.accelerometer; }) &&
      std::any_of(columns.begin(), columns.end(), [](const AllanColumn& c) { return !c.accelerometer; });
  GnuplotFiles files;
  files.data = {{base + ".dat", std::move(dat)}};
  files.pngs = {png};
  files.script_path = base + ".gp";
  const auto script = [&](const PlotFileName& name) {
    std::string gp = fmt::format(
        "# gnuplot script written by gyrocal allan\nset terminal pngcairo size 1000,750\nset output {}\n"
        "set logscale xy\nset format y '10^{{%L}}'\nset format x '10^{{%L}}'\nset grid xtics ytics mxtics mytics\n"
        "set xlabel 'cluster time tau (s)'\nset ylabel 'overlapping Allan deviation ({})'\nset key bottom left\n"
        "set title 'Allan deviation: points with 1 sigma intervals, lines the fitted noise model'\n",
        name(png), mixed ? "deg/s for g*, m/s^2 for a*" : (columns.front().accelerometer ? "m/s^2" : "deg/s"));
    const char* colours[] = {"#0072bd", "#d95319", "#77ac30", "#7e2f8e", "#edb120", "#4dbeee"};
    gp += "plot ";
    for (std::size_t i = 0; i < columns.size(); ++i) {
      const char* colour = colours[i % 6];
      gp += fmt::format(
          "{}{} index {} using 1:2:3:4 with yerrorbars pt 7 ps 0.8 lc rgb '{}' title {} noenhanced, "
          "'' index {} using 1:5 with lines dt 2 lw 2 lc rgb '{}' notitle",
          i ? ", " : "", name(files.data[0].first), i, colour, gnuplot_string(columns[i].name), i, colour);
    }
    gp += "\n";
    return gp;
  };
  return plot_with_gnuplot(files, script);
}

}  // namespace gyrocal
