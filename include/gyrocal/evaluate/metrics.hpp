// Figures of merit of a rate test, per gyro axis: the data reduction of IEEE Std 952-1997
// (single-axis interferometric optic gyros) and IEEE Std 1431-2004 (Coriolis vibratory gyros),
// with the terms as IEEE Std 528 defines them.
//
// For axis i the plateaus about axis i give pairs (input x = true rate on axis i, output y = mean
// gyro output of axis i), all in deg/s. Then:
//
//   scale factor K, bias b     least-squares line y = b + K x through the sensed plateaus and the
//                              zero-rate ones; K in (deg/s output)/(deg/s input), the bias
//                              referred to the input, b / K, in deg/s
//   zero-rate bias             (mean output - K * mean true rate) / K over the zero-rate plateaus
//   nonlinearity               largest |y - b - K x| of those plateaus, as ppm of the full-scale
//                              output |K| max|x| (the largest rate tested), and the RMS residual
//   asymmetry                  (K+ - K-) / K in ppm, K+ and K- the slopes of the line
//                              y = b + K+ max(x, 0) + K- min(x, 0) (one bias, two slopes)
//   cross-axis sensitivity     slope of y_i against x_j over the sensed plateaus about axis j, as
//                              a percentage of K_i
//   threshold                  per sign, the smallest tested input r for which r and every larger
//                              tested input of that sign give at least 50 % of the output change the
//                              nominal scale factor predicts, (y - y0) / (K (x - x0)) >= 0.5, with y0,
//                              x0 the zero-rate plateaus before and after it on the same axis (the
//                              nearest ones that exist); the threshold is the larger of the two
//                              signs (IEEE Std 528: "the largest absolute value of the minimum
//                              input..."). Inputs that fail the criterion are not sensed: they are
//                              listed and left out of the line fit, never hidden.
//   resolution                 the same criterion for increments d above a base rate B: the
//                              smallest tested d for which it and every larger one give at least
//                              50 % of the expected output change K d against the B plateaus
//                              before and after it (plan --resolution-test B)
//   bias stability             1 sigma of consecutive 10 s and 100 s averages of the output over
//                              the longest zero-rate plateau, referred to the input and given in
//                              deg/h (needs the log and two or more averages)
//
// The nominal scale factor of the 50 % criterion is K itself, found by iterating fit and
// classification until the set of sensed plateaus no longer changes.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/core/json_fwd.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

struct StabilityFigure {
  double window_s = 0;
  std::size_t averages = 0;  // windows averaged; below 2 the figure is absent (NaN)
  double sigma_dph = NAN;    // 1 sigma of the window averages, deg/h
};

struct AxisMetrics {
  int axis = 0;
  std::size_t plateaus_fitted = 0;
  double scale_factor = NAN;                       // (deg/s output)/(deg/s input)
  double bias_fit_dps = NAN, bias_zero_dps = NAN;  // input-referred, deg/s
  double full_scale_input_dps = NAN;               // largest |input| tested on the axis
  double nonlinearity_ppm = NAN;                   // of full-scale output: largest residual
  double nonlinearity_rms_ppm = NAN;               // of full-scale output: RMS residual
  double residual_max_dps = NAN;                   // the largest residual itself, deg/s
  double scale_factor_pos = NAN, scale_factor_neg = NAN;
  double asymmetry_ppm = NAN;
  double cross_axis_percent[3] = {NAN, NAN, NAN};  // by input axis; NaN on the diagonal
  double threshold_dps = NAN;                      // larger of the two signs
  double threshold_pos_dps = NAN, threshold_neg_dps = NAN;
  bool threshold_upper_bound = false;  // the smallest tested input already passed
  std::vector<double> not_sensed_dps;  // tested inputs failing the 50 % criterion
  double resolution_base_dps = NAN, resolution_dps = NAN;
  bool resolution_upper_bound = false;
  std::size_t resolution_steps = 0;  // increments tested
  StabilityFigure bias_stability_10s, bias_stability_100s;
};

struct MetricsOptions {
  double criterion = 0.5;                     // the fraction of the expected output (IEEE Std 528: 50 %)
  std::optional<double> resolution_base_dps;  // unset: the nonzero rate with the most plateaus on the axis, if 3+
  double resolution_max_step_dps = 1.0;       // increments above the base up to this count as resolution steps
  void validate() const;                      // throws a usage Error naming the first setting out of range
};

struct Metrics {
  std::string source;
  double criterion = 0.5;
  std::array<AxisMetrics, 3> axes;
  std::vector<std::string> notes;  // what could not be computed, and why
};

// log (optional) is the log the means were segmented from: it gives the bias stability.
Metrics compute_metrics(const PlateauTable& means, const RateLog* log = nullptr, const MetricsOptions& options = {});

// {"x": {...}, "y": {...}, "z": {...}, "notes": [...]}; absent figures are null.
Json metrics_to_json(const Metrics& metrics);
std::string metrics_table(const Metrics& metrics);

}  // namespace gyrocal
