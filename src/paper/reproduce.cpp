#include "gyrocal/paper/reproduce.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <sstream>

#include "gyrocal/core/builtin_data.hpp"
#include "gyrocal/core/csv_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/core/text_table.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/report/gnuplot.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/device.hpp"
#include "gyrocal/sim/sim.hpp"

namespace gyrocal {

namespace {

// The rows of a small numeric CSV; at least one.
CsvTable numeric_csv(std::string_view text, const std::string& source) {
  CsvTable csv = parse_csv_table(text, source);
  if (csv.rows.empty()) throw_at(source, 0, "no data rows");
  return csv;
}

}  // namespace

PaperTables parse_paper_tables(std::string_view table1,
                               std::string_view k,
                               std::string_view validation,
                               const std::string& where) {
  PaperTables t;
  t.source = where + "table1_outer_frame_means.csv";
  const std::string s1 = where + "table1_outer_frame_means.csv", s2 = where + "scale_matrix_published.csv",
                    s3 = where + "validation.csv";
  const CsvTable c1 = numeric_csv(table1, s1);
  const std::size_t r = c1.column("rate_dps"), x = c1.column("x_dps"), y = c1.column("y_dps"), z = c1.column("z_dps");
  for (const CsvTable::Row& row : c1.rows) {
    t.rate_dps.push_back(c1.number(row, r));
    t.mean_dps.emplace_back(c1.number(row, x), c1.number(row, y), c1.number(row, z));
  }
  const CsvTable c2 = numeric_csv(k, s2);
  if (c2.rows.size() != 3 || c2.names.size() != 3) throw_at(s2, 0, "expected a 3x3 matrix");
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      t.K(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = c2.number(c2.rows[i], j);
  const CsvTable c3 = numeric_csv(validation, s3);
  for (const CsvTable::Row& row : c3.rows) {
    auto value = [&](const char* name) { return c3.number(row, c3.column(name)); };
    PaperTables::Run v;
    const double group = value("group");
    if (group != std::floor(group) || group < 0 || group > 1e6)
      throw_at(s3, row.line, "column 'group': expected a whole group number from 0 to 1000000");
    v.group = static_cast<int>(group);
    v.rate_dps = value("rate_dps");
    v.raw_dps = {value("raw_x"), value("raw_y"), value("raw_z")};
    v.trad_x_dps = value("trad_x");
    v.nn_x_dps = value("nn_x");
    v.trad_err_dps = value("trad_err");
    v.nn_err_dps = value("nn_err");
    t.validation.push_back(v);
  }
  return t;
}

PaperTables paper_tables() {
  return parse_paper_tables(builtin_data("paper/table1_outer_frame_means.csv"),
                            builtin_data("paper/scale_matrix_published.csv"), builtin_data("paper/validation.csv"),
                            "data/paper/");
}

PaperTables read_paper_tables(const std::string& folder) {
  const std::string f = folder + "/";
  return parse_paper_tables(read_text_file(f + "table1_outer_frame_means.csv"),
                            read_text_file(f + "scale_matrix_published.csv"), read_text_file(f + "validation.csv"), f);
}

std::vector<double> paper_validation_rates_dps() {
  std::vector<double> rates;
  for (const PaperTables::Run& run : paper_tables().validation) rates.push_back(run.rate_dps);
  return rates;
}

LineFit fit_line(const PaperTables& t, int axis, const std::vector<bool>& keep) {
  LineFit fit;
  std::vector<std::size_t> rows;
  for (std::size_t k = 0; k < t.rate_dps.size(); ++k)
    if (keep[k]) rows.push_back(k);
  fit.points = rows.size();
  const double n = static_cast<double>(rows.size());
  Eigen::MatrixXd A(static_cast<Eigen::Index>(rows.size()), 2);
  Eigen::VectorXd x(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    A.row(static_cast<Eigen::Index>(i)) << 1.0, t.rate_dps[rows[i]];
    x[static_cast<Eigen::Index>(i)] = t.mean_dps[rows[i]][axis];
  }
  const LsqSolution lsq = least_squares(A, x);
  if (rows.size() < 2 || !lsq.full_rank()) throw_at(t.source, 0, "Table 1: a line needs two or more distinct rates");
  fit.bias_dps = lsq.x(0, 0);
  fit.scale = lsq.x(1, 0);
  double ss = 0;
  for (std::size_t k = 0; k < t.rate_dps.size(); ++k) {
    const double e = t.mean_dps[k][axis] - (fit.bias_dps + fit.scale * t.rate_dps[k]);
    fit.residual_dps.push_back(keep[k] ? e : NAN);
    if (keep[k]) ss += e * e;
  }
  fit.residual_rms_dps = std::sqrt(ss / n);
  return fit;
}

void ReproduceOptions::validate() const {
  if (seeds < 1 || seeds > kMaxSeeds) throw_usage(fmt::format("--seeds must be from 1 to {}", kMaxSeeds));
}

Reproduction reproduce(const PaperTables& t, const ReproduceOptions& o) {
  o.validate();
  Reproduction r;
  r.tables = t;
  const std::size_t n = t.rate_dps.size();
  const std::vector<bool> all(n, true);
  r.line_all = fit_line(t, 0, all);
  // A point is sensed when its output is within 50 % of what the line predicts (the threshold
  // criterion of IEEE Std 528's definition of threshold); the zero-rate point is kept.
  r.sensed.assign(n, true);
  for (std::size_t k = 0; k < n; ++k) {
    const double expected = r.line_all.scale * t.rate_dps[k];
    if (t.rate_dps[k] != 0 && !within_fraction(t.mean_dps[k][0] - r.line_all.bias_dps, expected, 0.5))
      r.sensed[k] = false;
  }
  r.line_sensed = fit_line(t, 0, r.sensed);
  r.slope_y = fit_line(t, 1, all).scale;
  r.slope_z = fit_line(t, 2, all).scale;

  // Findings the arithmetic exposes.
  std::string unsensed;
  for (std::size_t k = 0; k < n; ++k)
    if (!r.sensed[k])
      unsensed += fmt::format("{}{:+g} ({:g})", unsensed.empty() ? "" : ", ", t.rate_dps[k], t.mean_dps[k][0]);
  r.findings.push_back(fmt::format(
      "Table 1's least-squares x line has scale {:.4f} and bias {:.4f} deg/s ({:.4f} and {:.4f} without the points the "
      "gyro does not sense: {}), not the published K_xx = {:.4f}: {:+.2f} % off.",
      r.line_all.scale, r.line_all.bias_dps, r.line_sensed.scale, r.line_sensed.bias_dps, unsensed, t.K(0, 0),
      100 * (t.K(0, 0) / r.line_all.scale - 1)));
  std::vector<std::size_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return t.rate_dps[a] < t.rate_dps[b]; });
  for (std::size_t k = 1; k < n; ++k) {
    const std::size_t a = order[k - 1], b = order[k];
    if (t.mean_dps[b][0] < t.mean_dps[a][0])
      r.findings.push_back(fmt::format("Table 1 is not monotonic: {:+g} deg/s reads {:g} but {:+g} deg/s reads {:g}.",
                                       t.rate_dps[a], t.mean_dps[a][0], t.rate_dps[b], t.mean_dps[b][0]));
  }
  const Eigen::Matrix3d K_inv = t.K.inverse();
  for (const auto& v : t.validation) {
    Eigen::Vector3d raw = v.raw_dps;
    if (std::abs(v.rate_dps) > 5 && raw[0] * v.rate_dps < 0) {
      r.findings.push_back(fmt::format(
          "Group {} is a {:+g} deg/s run but its raw x is printed as {:g}, while both published compensated values "
          "({:g}, {:g}) are positive: the raw sign is a misprint; {:g} is used below (|raw| / rate = {:.4f}).",
          v.group, v.rate_dps, raw[0], v.trad_x_dps, v.nn_x_dps, -raw[0], std::abs(raw[0] / v.rate_dps)));
      raw[0] = -raw[0];
    }
    r.raw_used_dps.push_back(raw);
    const double with_K = (K_inv * raw)[0];
    const double with_line = (raw[0] - r.line_all.bias_dps) / r.line_all.scale;
    r.trad_published_K_x_dps.push_back(with_K);
    r.trad_line_x_dps.push_back(with_line);
    if (std::abs(with_K - v.trad_x_dps) > 0.05)
      r.findings.push_back(fmt::format(
          "Group {} ({:+g} deg/s): the published K gives a traditional x of {:.2f} (x / K_xx = {:.2f}), Table 1's line "
          "{:.2f}; the paper prints {:.2f} (error {:.2f}, recomputed {:.2f} and {:.2f}).",
          v.group, v.rate_dps, with_K, raw[0] / t.K(0, 0), with_line, v.trad_x_dps, v.trad_err_dps,
          std::abs(with_K - v.rate_dps), std::abs(with_line - v.rate_dps)));
  }

  // The network on Table 1 (the only frame published: the targets' y and z are all zero, so the
  // network learns the x rate only, and the y and z inputs carry Table 1's cross-axis readings).
  PlateauTable means;
  for (std::size_t k = 0; k < n; ++k) {
    Plateau p;
    p.axis = 0;
    p.rate_dps = t.rate_dps[k];
    p.true_dps = {t.rate_dps[k], 0, 0};
    p.raw_dps = t.mean_dps[k];
    p.n = 12000;
    means.rows.push_back(p);
  }
  r.seeds = o.seeds;
  std::vector<std::vector<double>> x(t.validation.size()), err(t.validation.size());
  for (int s = 0; s < o.seeds; ++s) {
    NnSettings settings;
    settings.seed = o.seed + static_cast<std::uint64_t>(s);
    const NnFit fit = fit_nn(FitData{means, nullptr, {}}, settings);
    for (std::size_t g = 0; g < t.validation.size(); ++g) {
      const double w = fit.model->rate_dps(r.raw_used_dps[g])[0];
      x[g].push_back(w);
      err[g].push_back(std::abs(w - t.validation[g].rate_dps));
    }
  }
  for (std::size_t g = 0; g < t.validation.size(); ++g) {
    r.nn_median_x_dps.push_back(quantile(x[g], 0.5));
    r.nn_min_x_dps.push_back(*std::min_element(x[g].begin(), x[g].end()));
    r.nn_max_x_dps.push_back(*std::max_element(x[g].begin(), x[g].end()));
    r.nn_median_err_dps.push_back(quantile(err[g], 0.5));
    r.nn_q1_err_dps.push_back(quantile(err[g], 0.25));
    r.nn_q3_err_dps.push_back(quantile(err[g], 0.75));
  }
  // The headline: traditional against network error at the low validation rates.
  for (std::size_t g = 0; g < t.validation.size(); ++g) {
    const auto& v = t.validation[g];
    if (std::abs(v.rate_dps) < 1.5 || std::abs(v.rate_dps) > 5) continue;
    const double trad = std::abs(r.trad_line_x_dps[g] - v.rate_dps);
    r.findings.push_back(fmt::format(
        "At {:+g} deg/s the paper's traditional/network error ratio is {:.2f} / {:.2f} = {:.2f}; recomputed, Table 1's "
        "line gives {:.2f} and the retrained network {:.2f} (median of {} seeds, quartiles {:.2f} to {:.2f}): ratio "
        "{:.2f}.",
        v.rate_dps, v.trad_err_dps, v.nn_err_dps, v.trad_err_dps / v.nn_err_dps, trad, r.nn_median_err_dps[g], o.seeds,
        r.nn_q1_err_dps[g], r.nn_q3_err_dps[g], r.nn_median_err_dps[g] > 0 ? trad / r.nn_median_err_dps[g] : INFINITY));
  }

  if (o.simulate) {
    SeriesPlanOptions po;
    po.frames = {Frame::outer};
    const RatePlan plan = make_series_plan(po);
    const RateLog log = simulate(plan, load_device("paper"), SimOptions(o.seed));
    const SegmentResult seg = segment(log, &plan);
    for (std::size_t k = 0; k < n; ++k) {
      double value = NAN;
      for (const Plateau& p : seg.table.rows)
        if (p.rate_dps == t.rate_dps[k]) value = p.raw_dps[0];
      r.simulated_x_dps.push_back(value);
    }
  }
  return r;
}

// ---------------------------------------------------------------- reports

namespace {

std::string f(double v, int digits = 4) { return std::isnan(v) ? "-" : fmt::format("{:.{}f}", v, digits); }

TextTable table1(const Reproduction& r) {
  TextTable t{{"rate_dps", "x_dps", "fit_dps", "residual_dps", "sensed", "simulated_x_dps", "difference_%"}, {}};
  const PaperTables& p = r.tables;
  for (std::size_t k = 0; k < p.rate_dps.size(); ++k) {
    const double fit = r.line_all.bias_dps + r.line_all.scale * p.rate_dps[k];
    const double sim = k < r.simulated_x_dps.size() ? r.simulated_x_dps[k] : NAN;
    t.rows.push_back({fmt::format("{:g}", p.rate_dps[k]), fmt::format("{:g}", p.mean_dps[k][0]), f(fit, 3),
                      f(r.line_all.residual_dps[k], 3), r.sensed[k] ? "yes" : "no", f(sim, 3),
                      std::abs(p.mean_dps[k][0]) > 0.5 ? f(100 * (sim / p.mean_dps[k][0] - 1), 2) : "-"});
  }
  return t;
}

TextTable lines(const Reproduction& r) {
  const Eigen::Matrix3d& K = r.tables.K;
  return {{"quantity", "published", "recomputed", "recomputed, sensed points only"},
          {{"K_xx (x scale)", f(K(0, 0)), f(r.line_all.scale), f(r.line_sensed.scale)},
           {"x bias (deg/s)", "not given", f(r.line_all.bias_dps), f(r.line_sensed.bias_dps)},
           {"x residual RMS (deg/s)", "-", f(r.line_all.residual_rms_dps), f(r.line_sensed.residual_rms_dps)},
           {"K_yx (y against x rate)", f(K(1, 0)), f(r.slope_y), "-"},
           {"K_zx (z against x rate)", f(K(2, 0)), f(r.slope_z), "-"}}};
}

TextTable validation_table(const Reproduction& r) {
  TextTable t{
      {"group", "rate_dps", "raw_x", "trad_x paper", "trad_x K", "trad_x line", "trad_err paper", "trad_err K",
       "trad_err line", "nn_x paper", "nn_x median", "nn_x range", "nn_err paper", "nn_err median", "nn_err quartiles"},
      {}};
  const auto& v = r.tables.validation;
  for (std::size_t g = 0; g < v.size(); ++g)
    t.rows.push_back(
        {std::to_string(v[g].group), fmt::format("{:g}", v[g].rate_dps), fmt::format("{:g}", r.raw_used_dps[g][0]),
         f(v[g].trad_x_dps, 2), f(r.trad_published_K_x_dps[g], 2), f(r.trad_line_x_dps[g], 2), f(v[g].trad_err_dps, 2),
         f(std::abs(r.trad_published_K_x_dps[g] - v[g].rate_dps), 2),
         f(std::abs(r.trad_line_x_dps[g] - v[g].rate_dps), 2), f(v[g].nn_x_dps, 2), f(r.nn_median_x_dps[g], 2),
         fmt::format("{:.2f} to {:.2f}", r.nn_min_x_dps[g], r.nn_max_x_dps[g]), f(v[g].nn_err_dps, 2),
         f(r.nn_median_err_dps[g], 2), fmt::format("{:.2f} to {:.2f}", r.nn_q1_err_dps[g], r.nn_q3_err_dps[g])});
  return t;
}

}  // namespace

std::string reproduction_text(const Reproduction& r) {
  std::string s = "The source paper recomputed from its published tables (Cheng et al. 2018)\n\n";
  s += "1. Table 1 (outer frame): least-squares line of the output against the rate\n" + lines(r).text() + "\n";
  s += table1(r).text() + "\n";
  s += fmt::format(
      "2-3. Tables 3 and 4: the traditional model recomputed from Table 2 (published K with zero bias, and "
      "Table 1's line), and the network retrained on Table 1's {} points over {} seeds (outer frame only: "
      "the network learns the x rate alone)\n",
      r.tables.rate_dps.size(), r.seeds);
  s += validation_table(r).text() + "\n4-5. What the numbers do and do not support\n";
  for (const std::string& line : r.findings) s += "  - " + line + "\n";
  return s;
}

std::string reproduction_markdown(const Reproduction& r,
                                  const std::string& calibration_plot,
                                  const std::string& error_plot) {
  std::string s =
      "# The source paper recomputed from its published tables\n\n"
      "Cheng, Xu, Xu, Liang, \"Calibration and Compensation of MEMS Gyroscope With Neural Network\", "
      "Piezoelectrics & Acoustooptics 40(1), 2018. Written by `gyrocal reproduce`.\n\n";
  s += "## Table 1: the calibration line\n\n" + lines(r).markdown() + "\n" + table1(r).markdown() + "\n";
  if (!calibration_plot.empty()) s += "![Table 1 calibration curve](" + calibration_plot + ")\n\n";
  s += fmt::format(
      "## Tables 3 and 4 recomputed\n\nTraditional model with the published K (zero bias: the paper gives "
      "none) and with Table 1's own line; the network retrained on Table 1 ({} seeds).\n\n",
      r.seeds);
  s += validation_table(r).markdown() + "\n";
  if (!error_plot.empty()) s += "![Validation errors](" + error_plot + ")\n\n";
  s += "## What the numbers do and do not support\n\n";
  for (const std::string& line : r.findings) s += "- " + line + "\n";
  return s;
}

std::string write_reproduction_plots(const Reproduction& r, const std::string& base) {
  const PaperTables& p = r.tables;
  std::string cal = "# rate_dps x_dps fit_dps residual_dps sensed\n";
  double blind = 0;
  for (std::size_t k = 0; k < p.rate_dps.size(); ++k) {
    cal += fmt::format("{} {} {} {} {}\n", p.rate_dps[k], p.mean_dps[k][0],
                       r.line_all.bias_dps + r.line_all.scale * p.rate_dps[k], r.line_all.residual_dps[k],
                       r.sensed[k] ? 1 : 0);
    if (!r.sensed[k]) blind = std::max(blind, std::abs(p.rate_dps[k]));
  }
  std::string err = "# rate_dps trad_paper trad_line nn_paper nn_median nn_q1 nn_q3\n";
  for (std::size_t g = 0; g < p.validation.size(); ++g)
    err += fmt::format("{} {} {} {} {} {} {}\n", p.validation[g].rate_dps, p.validation[g].trad_err_dps,
                       std::abs(r.trad_line_x_dps[g] - p.validation[g].rate_dps), p.validation[g].nn_err_dps,
                       r.nn_median_err_dps[g], r.nn_q1_err_dps[g], r.nn_q3_err_dps[g]);
  GnuplotFiles files;
  files.data = {{base + "-table1.dat", std::move(cal)}, {base + "-errors.dat", std::move(err)}};
  files.pngs = {base + "-table1.png", base + "-errors.png"};
  files.script_path = base + "-plots.gp";
  const auto script = [&](const PlotFileName& name) {
    return fmt::format(
        "set terminal pngcairo size 900,800\nset output {0}\nset multiplot layout 2,1\n"
        "set object 1 rect from {1},graph 0 to {2},graph 1 fc rgb '#eeeeee' fs solid behind\n"
        "set title 'Table 1: x output against rate (shaded: not sensed), fit x = {3:.4f} rate {4:+.4f}'\n"
        "set xlabel 'rate (deg/s)'\nset ylabel 'x output (deg/s)'\nset key top left\n"
        "plot {5} using 1:3 with lines lw 2 title 'least-squares line', '' using 1:2 with points pt 7 title "
        "'Table 1'\n"
        "set title 'residuals from the line'\nset ylabel 'residual (deg/s)'\n"
        "plot {5} using 1:4 with impulses lw 3 title 'residual'\nunset multiplot\nunset object 1\n"
        "set output {6}\nset terminal pngcairo size 900,500\nset logscale y\nset key top left\n"
        "set title 'Validation errors against rate'\nset xlabel 'rate (deg/s)'\nset ylabel 'absolute error (deg/s)'\n"
        "plot {7} using 1:2 with points pt 5 ps 1.5 title 'traditional, paper', "
        "'' using 1:3 with points pt 4 ps 1.5 title 'traditional, recomputed (Table 1 line)', "
        "'' using 1:4 with points pt 7 ps 1.5 title 'network, paper', "
        "'' using 1:5:6:7 with yerrorbars pt 6 ps 1.5 title 'network, retrained (median, quartiles)'\n",
        name(files.pngs[0]), -blind, blind, r.line_all.scale, r.line_all.bias_dps, name(files.data[0].first),
        name(files.pngs[1]), name(files.data[1].first));
  };
  return plot_with_gnuplot(files, script);
}

}  // namespace gyrocal
