// Model comparison by leave-one-rate-out cross-validation.
//
// For each rate magnitude m > 0 in the plateau means, every model is refitted without the
// plateaus at +m and -m on all frames and predicts them; the error is taken on the rotated axis
// against the plateau's true rate, as validation does. The zero-rate plateaus are never held out
// (every model needs them for its bias). A model that learns from seeds (the network) runs its
// restarts inside each fold, choosing among them by its own validation subset of the fold's
// training data, so its luck enters the score.
//
// The errors are summarised per band (low: |rate| <= low_band_dps, high: above) as mean absolute
// errors with percentile-bootstrap confidence intervals: the held-out rate magnitudes (the folds)
// are resampled with replacement, since the plateaus of one fold share one fitted model.
// Models are ranked in each band by its mean, and listed by their rank in the high band (then the
// low): a sum of the two would let the low band, on a gyro with a blind zone, rank the models by
// rates none of them can sense. With sensed_from_dps (compare --sensed-only: the threshold metrics
// finds, per axis) the rates below it are left out of the bands. With a validation table the
// models fitted on all means are also scored on it. rescore() scores the same fits again with
// other bands or sensed rates, without refitting.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "gyrocal/core/json.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

struct CompareModel {
  std::string type;                // a registered model type: linear, nn, table, ...
  Json settings = Json::object();  // its options, as fit takes them
  std::string label;               // name in the results; empty: type(key=value,...)
};

// The models compared by default: these types (every registered one when empty), the poly model
// of degree poly_degree and the network with nn_restarts restarts from seed, each labelled by its
// type. gyrocal compare and gyrocal demo both use it.
inline constexpr int kComparePolyDegree = 3;
inline constexpr int kCompareNnRestarts = 5;
std::vector<CompareModel> comparison_models(const std::vector<std::string>& types = {},
                                            int poly_degree = kComparePolyDegree,
                                            int nn_restarts = kCompareNnRestarts,
                                            std::uint64_t seed = 1);

struct CompareOptions {
  std::vector<CompareModel> models;  // empty: every registered type with default settings
  double low_band_dps = 5.0;
  std::size_t bootstrap_resamples = 2000;
  double confidence = 0.95;
  std::uint64_t seed = 1;  // of the bootstrap
  const PlateauTable* validation = nullptr;
  // Per axis: held-out and validation plateaus of that axis below this |rate| are left out of the
  // bands (0: none).
  std::array<double, 3> sensed_from_dps = {0, 0, 0};
  unsigned threads = 0;  // folds fitted in parallel; 0: all hardware threads
  std::function<void(double fraction_done)> progress;
  // Throws a usage Error for a confidence outside (0, 1) or a model type that does not exist.
  void validate() const;
};

struct HeldOutError {
  int axis = 0;
  double rate_dps = 0;       // commanded rate of the held-out plateau
  double abs_error_dps = 0;  // |prediction - true rate| on its axis
  std::size_t plateau = 0;   // index in its table (the means, or the validation table)
};

struct BandSummary {
  std::size_t count = 0;  // errors in the band
  double mean_dps = NAN;  // mean absolute error
  double ci_low_dps = NAN, ci_high_dps = NAN;
};

struct ModelComparison {
  std::string model;
  std::size_t parameters = 0;                   // of the model fitted on all means
  BandSummary low, high;                        // cross-validation
  BandSummary validation_low, validation_high;  // on the validation table (count 0 without one)
  std::vector<HeldOutError> held_out;           // every held-out plateau, sensed or not
  std::vector<HeldOutError> validated;          // every validation plateau (the model fitted on all means)
  std::vector<std::string> failures;            // folds the model could not be fitted in, with the reason
  int low_rank = 0, high_rank = 0;              // 1 best in the band; 0: not ranked (a failure, or no rate in it)
};

struct Comparison {
  double low_band_dps = 5.0, confidence = 0.95;
  std::array<double, 3> sensed_from_dps = {0, 0, 0};
  std::size_t bootstrap_resamples = 2000;
  std::uint64_t seed = 1;
  std::vector<double> held_out_dps;  // the rate magnitudes held out, ascending
  bool has_validation = false;
  std::vector<ModelComparison> models;  // best first
};

Comparison compare_models(const PlateauTable& means, const CompareOptions& options = {});
// Per axis, the threshold compute_metrics finds on these means (IEEE Std 528's 50 % criterion),
// for sensed_from_dps: 0 where the axis has none.
std::array<double, 3> sensed_from_metrics(const PlateauTable& means);
// The same folds scored with options' bands, intervals and sensed rates (its models, validation
// and threads are not used).
Comparison rescore(const Comparison& comparison, const CompareOptions& options);

// Flat array: per model and held-out plateau {model, axis, rate_dps, abs_error_dps}; per model
// {model, summary: true, low_band_dps, high_band_dps, their CIs, parameters, ...}.
Json comparison_to_json(const Comparison& comparison);
// The ranked table, then (per_rate) the mean error at each held-out rate magnitude.
std::string comparison_table(const Comparison& comparison, bool per_rate = true);

// Mean of values and its percentile-bootstrap interval, resampling whole groups (values with
// the same group index move together). Exposed for tests.
BandSummary bootstrap_mean(const std::vector<double>& values,
                           const std::vector<std::size_t>& group,
                           std::size_t resamples,
                           double confidence,
                           std::uint64_t seed);

}  // namespace gyrocal
