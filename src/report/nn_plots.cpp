#include "gyrocal/report/nn_plots.hpp"

#include <cmath>
#include <fmt/format.h>

#include "gyrocal/report/gnuplot.hpp"

namespace gyrocal {

PlotResult write_nn_plots(const NnFit& fit, const std::string& base) {
  PlotResult result;
  const NnModel& model = *fit.model;
  // Regression data: every output component of every sample, by subset.
  const char* names[] = {"Training", "Validation", "Test", "All"};
  std::vector<double> t[4], y[4];
  const std::size_t n = static_cast<std::size_t>(fit.raw_dps.cols());
  std::string reg = "# subset target_dps output_dps (0 training, 1 validation, 2 test)\n";
  // All outputs through the batch path at once (raw-sample fits have hundreds of thousands).
  Eigen::MatrixXd outputs(3, static_cast<Eigen::Index>(n));
  {
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> raw = fit.raw_dps;
    const double* in[3] = {raw.row(0).data(), raw.row(1).data(), raw.row(2).data()};
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out(3, static_cast<Eigen::Index>(n));
    double* o[3] = {out.row(0).data(), out.row(1).data(), out.row(2).data()};
    model.rate_dps_batch(in, o, n);
    outputs = out;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d out = outputs.col(static_cast<Eigen::Index>(i));
    for (int k = 0; k < 3; ++k) {
      const double target = fit.true_dps(k, static_cast<Eigen::Index>(i));
      const int s = fit.subset[i];
      t[s].push_back(target);
      y[s].push_back(out[k]);
      t[3].push_back(target);
      y[3].push_back(out[k]);
      reg += fmt::format("{} {} {}\n", s, target, out[k]);
    }
  }
  std::string perf = "# epoch train_mse val_mse test_mse (scaled targets)\n";
  for (const EpochRecord& e : model.training.epochs)
    perf += fmt::format("{} {} {} {}\n", e.epoch, e.train_mse, e.val_mse, e.test_mse);
  Regression lines[4];
  for (int s = 0; s < 4; ++s) lines[s] = regress(t[s], y[s]);
  const int best = model.training.best_epoch;
  const double best_val =
      model.training.epochs.empty() ? 0 : model.training.epochs[static_cast<std::size_t>(best)].val_mse;

  GnuplotFiles files;
  files.data = {{base + "-regression.dat", std::move(reg)}, {base + "-performance.dat", std::move(perf)}};
  files.pngs = {base + "-regression.png", base + "-performance.png"};
  files.script_path = base + "-plots.gp";
  const auto script = [&](const PlotFileName& name) {
    std::string gp = fmt::format(
        "# gnuplot script written by gyrocal fit --model nn\nset terminal pngcairo size 1000,900\n"
        "set output {}\nset multiplot layout 2,2\nset key bottom right\n"
        "set xlabel 'target (deg/s)'\nset ylabel 'output (deg/s)'\n",
        name(files.pngs[0]));
    const char* colours[] = {"#0072bd", "#77ac30", "#d95319", "#000000"};
    for (int s = 0; s < 4; ++s) {
      const Regression& g = lines[s];
      const std::string select = s == 3 ? "1" : fmt::format("($1=={}?$3:1/0)", s);
      gp += fmt::format("set title '{}: R = {:.5f}'\n", names[s], g.r);
      gp += fmt::format(
          "plot {} using 2:{} with points pt 7 ps 0.4 lc rgb '{}' title 'data', "
          "x with lines dt 2 lc rgb '#888888' title 'Y = T', {:.9g}*x+{:.9g} with lines lw 2 lc rgb '{}' "
          "title 'fit: output = {:.4f} target {:+.4f}'\n",
          name(files.data[0].first), s == 3 ? "3" : select, colours[s], g.slope, g.offset, colours[s], g.slope,
          g.offset);
    }
    gp += fmt::format(
        "unset multiplot\nset terminal pngcairo size 900,600\nset output {0}\n"
        "set logscale y\nset key top right\nset xlabel 'epoch'\nset ylabel 'mean squared error (scaled targets)'\n"
        "set title 'Best validation performance {1:.4g} at epoch {2}'\n"
        "set arrow from {2}, graph 0 to {2}, graph 1 nohead dt 3 lc rgb '#444444'\n"
        "plot {3} using 1:2 with lines lw 2 lc rgb '#0072bd' title 'Train', "
        "'' using 1:3 with lines lw 2 lc rgb '#77ac30' title 'Validation', "
        "'' using 1:4 with lines lw 2 lc rgb '#d95319' title 'Test', "
        "'-' with points pt 6 ps 2 lc rgb '#77ac30' title 'Best'\n{2} {1}\ne\n",
        name(files.pngs[1]), best_val > 0 ? best_val : 1e-30, best, name(files.data[1].first));
    return gp;
  };
  result.note = plot_with_gnuplot(files, script);
  for (const auto& d : files.data) result.files.push_back(d.first);
  result.files.push_back(files.script_path);
  if (!result.note.empty()) return result;
  for (const std::string& png : files.pngs) result.files.push_back(png);
  return result;
}

}  // namespace gyrocal
