// The thermal fit (fit --thermal): the gyro's bias against its temperature from a static session.
//
// The log is first reduced to one-second means of t, gx, gy, gz and temp (ThermalSeries), which is
// all the fit needs: a day at 100 Hz is 86 400 means. Then, per axis:
// - the means are put in bins of equal temperature width and each bin counts once, whatever time
//   the session spent there (a slow end of a ramp would otherwise outweigh the rest);
// - a polynomial of the chosen degree about the range's middle is fitted to the bins' means by
//   least squares (SVD), with standard errors of every coefficient from the bins' residuals;
// - the degree is checked against the distinct temperatures the log covers (two isothermal
//   clusters allow a line), and --degree auto takes the degree with the least held-out error;
// - the hysteresis term, when asked, is a first-order lag of the temperature whose time constant is
//   chosen by the held-out error, and kept (auto) only when it lowers that error by 10 % or more.
// Held-out errors come from temperature bands left out in turn (folds), measured on the one-second
// means so that heating and cooling each count, with every bin weighted alike.
#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/log/log.hpp"
#include "gyrocal/models/thermal.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

struct ThermalSeries {
  std::string source;
  std::vector<double> t_s, temp_c;             // of each mean
  std::array<std::vector<double>, 3> raw_dps;  // gx, gy, gz means
  std::vector<double> samples;                 // samples in each mean
  std::size_t total_samples = 0;
  double min_temp_c = INFINITY, max_temp_c = -INFINITY;  // of the samples (a lag keeps within them)
  std::size_t size() const { return t_s.size(); }
};

// One-second means of a log's samples (interval_s long each, by the log's time), read in blocks.
// Refuses a log without a temp column or whose true-rate columns say that it turns.
ThermalSeries read_thermal_series(const std::string& path, const LogReadOptions& options, double interval_s = 1.0);
ThermalSeries thermal_series(const RateLog& log, double interval_s = 1.0);

enum class Hysteresis { off, lag, automatic };
Hysteresis parse_hysteresis(const std::string& name);  // off, lag, auto

struct ThermalFitOptions {
  int degree = 3;  // -1: chosen by held-out error, from 0 to max_degree
  int max_degree = 5;
  double bin_c = 1;        // temperature bin width
  double min_span_c = 10;  // narrower logs are refused
  Hysteresis hysteresis = Hysteresis::automatic;
  bool equal_temperature_weights = true;  // false: every mean alike, i.e. weighted by time (for comparison)
  int folds = 5;
  void validate() const;  // a usage Error naming the flag out of range
};

// The drift of a bias over a session: per axis, max minus min and RMS about the mean of its 10 s means.
struct DriftStats {
  Eigen::Vector3d peak_to_peak_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d rms_dps = Eigen::Vector3d::Zero();
};

// One soak of a rate-table run at several temperatures: the linear model fitted to its plateaus.
struct Soak {
  double temp_c = 0;  // its plateaus' mean temperature
  std::size_t plateaus = 0;
  Eigen::Vector3d bias_dps = Eigen::Vector3d::Zero();
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
};

struct ThermalFitReport {
  std::size_t samples = 0, means = 0, bins = 0, distinct_temperatures = 0;
  double span_c = 0;
  int degree = 0;
  std::vector<std::string> warnings;                                   // also passed to the caller as they arise
  std::vector<std::pair<int, double>> degree_heldout_dps;              // --degree auto: held-out RMS by degree
  double heldout_no_lag_dps = 0, heldout_lag_dps = 0, best_lag_s = 0;  // hysteresis (not off)
  bool lag_kept = false;
  bool hysteresis_tried = false;
  DriftStats raw, compensated;       // on the session fitted (a static session)
  std::vector<Soak> soaks;           // rate-table runs at several soaks
  double soak_heldout_rate_dps = 0;  // RMS rate error of each soak's plateaus, predicted from the others
  Json to_json() const;
  std::string text() const;  // for a person
};

struct ThermalFit {
  std::unique_ptr<ThermalModel> model;
  ThermalFitReport report;
};

// base may be null. The model carries the report in its "fit" record.
ThermalFit fit_thermal(const ThermalSeries& series, const ThermalFitOptions& options, std::unique_ptr<Model> base);

// From rate-table runs at several soak temperatures (plan --temperatures): the plateaus fall in
// soaks by their temperatures (a gap of 3 deg C or more between soaks), a linear model is fitted
// to each soak, and each of its 12 parameters becomes a polynomial of the temperature: the bias
// p(T) and the scale part K(T). The degree is options.degree (-1, the default here: the one with
// the least held-out error when each soak in turn is predicted from the others), at most one less
// than the soaks. temps: each plateau's temperatures (plateau_temperatures); a plateau whose
// temperature moved by more than 2 deg C (a zero-rate step while the chamber ramps) is left out.
struct PlateauTemperature {
  double mean_c = 0, min_c = 0, max_c = 0;
};
ThermalFit fit_thermal_soaks(const PlateauTable& means,
                             const std::vector<PlateauTemperature>& temps,
                             const ThermalFitOptions& o);

// The temp of each plateau's samples (from t_start_s to t_end_s), reading the log again; refused
// for a log without temp or a plateau without a time span.
std::vector<PlateauTemperature> plateau_temperatures(const std::string& path,
                                                     const LogReadOptions& options,
                                                     const PlateauTable& means);

// The drift of raw (correction null) or compensated output over a series: base applied after the
// offset when given (the compensated rate), else the raw output less the offset.
DriftStats thermal_drift(const ThermalSeries& series, const ThermalCorrection* correction, const Model* base);

// The series' temperatures through a lag (lag_s 0: as they are).
std::vector<double> lagged_temperatures(const ThermalSeries& series, double lag_s);

}  // namespace gyrocal
