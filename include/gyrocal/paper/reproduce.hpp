// The source paper recomputed from its own published tables (data/paper/).
//
// Everything here is arithmetic on the transcribed tables: the least-squares line of Table 1
// against the published K, the traditional compensation of Table 2 recomputed with the published
// K and with Table 1's own line, the network retrained on Table 1 over many seeds, the paper's
// headline ratio, the inconsistencies the numbers expose, and the `paper` simulator profile
// beside Table 1. The paper: Cheng, Xu, Xu, Liang, Piezoelectrics & Acoustooptics 40(1), 2018.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace gyrocal {

struct PaperTables {
  std::vector<double> rate_dps;                 // Table 1: outer-frame rates
  std::vector<Eigen::Vector3d> mean_dps;        // Table 1: mean x, y, z output
  Eigen::Matrix3d K = Eigen::Matrix3d::Zero();  // section 2.2
  struct Run {
    int group = 0;
    double rate_dps = 0;
    Eigen::Vector3d raw_dps = Eigen::Vector3d::Zero();
    double trad_x_dps = 0, nn_x_dps = 0, trad_err_dps = 0, nn_err_dps = 0;
  };
  std::vector<Run> validation;  // Tables 2, 3, 4
  std::string source;           // Table 1's file, for messages
};

// The built-in transcription (data/paper), or the CSVs in a folder.
PaperTables paper_tables();
PaperTables read_paper_tables(const std::string& folder);
// The three tables from their texts; where (a folder ending in '/', or "") names them in messages.
PaperTables parse_paper_tables(std::string_view table1,
                               std::string_view k,
                               std::string_view validation,
                               const std::string& where);
// The rates of the paper's six validation runs about the outer frame, in their order (Table 2 of
// the built-in transcription: -1, 2, -3, 30, -50, 70 deg/s).
std::vector<double> paper_validation_rates_dps();

struct LineFit {
  double scale = 0, bias_dps = 0, residual_rms_dps = 0;
  std::vector<double> residual_dps;  // per Table 1 point (NaN where left out)
  std::size_t points = 0;
};
// Least-squares line of Table 1's column `axis` against the rate, over the points kept.
LineFit fit_line(const PaperTables& t, int axis, const std::vector<bool>& keep);

struct Reproduction {
  PaperTables tables;
  LineFit line_all, line_sensed;    // x against rate, all points / without the unsensed ones
  std::vector<bool> sensed;         // per Table 1 point: output within 50 % of the line's prediction
  double slope_y = 0, slope_z = 0;  // cross-axis slopes of y and z against the rate
  // Table 3's traditional row recomputed, per validation run (raw x sign corrected where it
  // contradicts the rate).
  std::vector<Eigen::Vector3d> raw_used_dps;
  std::vector<double> trad_published_K_x_dps, trad_line_x_dps;
  // The network retrained on Table 1, per validation run, over the seeds.
  int seeds = 0;
  std::vector<double> nn_median_x_dps, nn_min_x_dps, nn_max_x_dps, nn_median_err_dps, nn_q1_err_dps, nn_q3_err_dps;
  // Inconsistencies in words, with their numbers.
  std::vector<std::string> findings;
  // The `paper` profile's simulated Table 1 (x), per point.
  std::vector<double> simulated_x_dps;
};

struct ReproduceOptions {
  std::uint64_t seed = 1;  // first network seed and the simulation's seed
  int seeds = 25;          // networks trained, 1 to kMaxSeeds
  bool simulate = true;
  static constexpr int kMaxSeeds = 10000;
  void validate() const;  // throws a usage Error naming the setting
};

Reproduction reproduce(const PaperTables& tables, const ReproduceOptions& options = {});

// The report as terminal text and as Markdown (the latter referring to the two plots by the
// file names given).
std::string reproduction_text(const Reproduction& r);
std::string reproduction_markdown(const Reproduction& r,
                                  const std::string& calibration_plot,
                                  const std::string& error_plot);
// Writes the two plots (PNG through gnuplot, with their data files); returns a note when gnuplot
// is missing, else "".
std::string write_reproduction_plots(const Reproduction& r, const std::string& base);

}  // namespace gyrocal
