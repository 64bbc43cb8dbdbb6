#include "gyrocal/report/nn_plots.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <map>
#include <tuple>

#include "gyrocal/core/stats.hpp"
#include "gyrocal/report/gnuplot.hpp"

namespace gyrocal {

namespace {

// The samples of one subset and output component whose targets fall in one 0.01 deg/s bin: a
// plateau's samples (the table's rate noise is far finer), drawn as one point with the range and
// spread of its outputs. A fit of raw samples has millions of them; its plot, a few hundred points.
constexpr double kTargetBinDps = 0.01;
struct Bin {
  RunningStats target, output, residual;
  double low = INFINITY, high = -INFINITY;
};
using BinKey = std::tuple<int, int, long long>;  // subset (3: all), component, target bin

// Every output of the network for raw (3 x n) through the batch path at once, 3 x n.
Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> outputs_of(const NnModel& model,
                                                                                  const Eigen::MatrixXd& raw_dps) {
  const std::size_t n = static_cast<std::size_t>(raw_dps.cols());
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> raw = raw_dps;
  const double* in[3] = {raw.row(0).data(), raw.row(1).data(), raw.row(2).data()};
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out(3, static_cast<Eigen::Index>(n));
  double* o[3] = {out.row(0).data(), out.row(1).data(), out.row(2).data()};
  model.rate_dps_batch(in, o, n);
  return out;
}

}  // namespace

PlotResult write_nn_plots(const NnFit& fit, const std::string& base) {
  PlotResult result;
  const NnModel& model = *fit.model;
  const char* names[] = {"Training", "Validation", "Test", "All"};
  // R and the regression line from every sample; the points drawn from their bins.
  RunningRegression lines[4];
  std::map<BinKey, Bin> bins;
  for_each_sample_block(
      fit, [&](const Eigen::MatrixXd& raw_dps, const Eigen::MatrixXd& true_dps, const std::vector<int>& subset) {
        const std::size_t n = static_cast<std::size_t>(raw_dps.cols());
        const auto outputs = outputs_of(model, raw_dps);
        for (std::size_t i = 0; i < n; ++i)
          for (int k = 0; k < 3; ++k) {
            const double target = true_dps(k, static_cast<Eigen::Index>(i));
            const double out = outputs(k, static_cast<Eigen::Index>(i));
            const int s = subset[i];
            const auto key = static_cast<long long>(std::llround(target / kTargetBinDps));
            for (int set : {s, 3}) {
              lines[set].add(target, out);
              Bin& b = bins[{set, k, key}];
              b.target.add(target);
              b.output.add(out);
              b.residual.add(out - target);
              b.low = std::min(b.low, out);
              b.high = std::max(b.high, out);
            }
          }
      });
  std::string reg =
      "# subset component target_dps output_mean_dps output_min_dps output_max_dps samples residual_mean_dps "
      "residual_sd_dps\n# subset 0 training, 1 validation, 2 test, 3 all; component 0, 1, 2: x, y, z; one row per "
      "0.01 deg/s of target\n";
  for (const auto& [key, b] : bins)
    reg += fmt::format("{} {} {:.9g} {:.9g} {:.9g} {:.9g} {} {:.9g} {:.9g}\n", std::get<0>(key), std::get<1>(key),
                       b.target.mean, b.output.mean, b.low, b.high, b.output.n, b.residual.mean, b.residual.sd());
  std::string perf = "# epoch train_mse val_mse test_mse (scaled targets)\n";
  for (const EpochRecord& e : model.training.epochs)
    perf += fmt::format("{} {} {} {}\n", e.epoch, e.train_mse, e.val_mse, e.test_mse);
  const int best = model.training.best_epoch;
  const double best_val =
      model.training.epochs.empty() ? 0 : model.training.epochs[static_cast<std::size_t>(best)].val_mse;

  GnuplotFiles files;
  files.data = {{base + "-regression.dat", std::move(reg)}, {base + "-performance.dat", std::move(perf)}};
  files.pngs = {base + "-regression.png", base + "-performance.png", base + "-residual.png"};
  files.script_path = base + "-plots.gp";
  const auto script = [&](const PlotFileName& name) {
    std::string gp = fmt::format(
        "# gnuplot script written by gyrocal fit --model nn\nset terminal pngcairo size 1000,900\n"
        "set output {}\nset multiplot layout 2,2\nset key bottom right\n"
        "set xlabel 'target (deg/s)'\nset ylabel 'output (deg/s)'\n",
        name(files.pngs[0]));
    const char* colours[] = {"#0072bd", "#77ac30", "#d95319", "#000000"};
    for (int s = 0; s < 4; ++s) {
      const Regression g = lines[s].result();
      gp += fmt::format("set title '{}: R = {:.5f} ({} outputs)'\n", names[s], g.r, g.n);
      gp += fmt::format(
          "plot {} using ($1=={}?$3:1/0):4:5:6 with yerrorbars pt 7 ps 0.5 lc rgb '{}' title 'outputs (mean, range)', "
          "x with lines dt 2 lc rgb '#888888' title 'Y = T', {:.9g}*x+{:.9g} with lines lw 2 lc rgb '{}' "
          "title 'fit: output = {:.4f} target {:+.4f}'\n",
          name(files.data[0].first), s, colours[s], g.slope, g.offset, colours[s], g.slope, g.offset);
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
    // The residual against the rate, per axis, over all samples: where the network misses.
    gp += fmt::format(
        "unset arrow\nunset logscale\nset terminal pngcairo size 1000,600\nset output {}\nset key top left\n"
        "set xlabel 'target (deg/s)'\nset ylabel 'output - target (deg/s)'\n"
        "set title 'Residual against rate, all samples: mean and 1 SD per plateau'\n"
        "plot 0 with lines dt 2 lc rgb '#888888' notitle",
        name(files.pngs[2]));
    for (int k = 0; k < 3; ++k)
      gp += fmt::format(", {} using ($1==3&&$2=={}?$3:1/0):8:9 with yerrorlines pt 7 ps 0.5 lc rgb '{}' title '{}'",
                        name(files.data[0].first), k, colours[k], "xyz"[k]);
    gp += "\n";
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
