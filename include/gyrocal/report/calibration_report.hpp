// gyrocal report: one HTML page (report/html.hpp) with every figure, every parameter with its
// standard error, and where they came from, for whatever a calibration has (docs/file-formats.md,
// "The HTML report"):
//   Summary     the models, the log (samples, duration, rate, temperature span), the plateaus;
//   Parameters  each model's numbers with their standard errors and units (b, K, K_a, G, the
//               thermal coefficients), the fit's statistics (condition number, residual RMS);
//   Rate table  the plateau means and each model's residual per plateau, with error bars;
//   Validation  the error per validation rate and model (validate --json);
//   Comparison  the cross-validation ranking (compare --json);
//   Figures of merit  per axis (metrics --json: IEEE Std 952 / 1431 rate-test data reduction);
//   Network     a network's training performance per epoch and its regression on the means;
//   Hand-held   the session with its rests shaded, each pose's gravity before and after, the turns;
//   Allan       the Allan deviation per axis with its interval and the fitted IEEE 952 terms;
//   Thermal     the bias against temperature, the fit and the log's one-second means;
//   Fit output  the tables the fit printed (a hand-held fit's poses and turns), as text;
//   Provenance  gyrocal's version, the command line, each input's SHA-256, the model format.
// Each section appears when its input is given.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "gyrocal/core/json.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/thermal_fit.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

struct ReportInput {
  std::string title = "gyrocal calibration report";
  std::vector<std::pair<std::string, Json>> models;  // (file name, the model's JSON)
  const PlateauTable* means = nullptr;
  const RateLog* log = nullptr;
  const ThermalSeries* thermal = nullptr;  // a thermal session's one-second means, when the caller has them

  std::string log_name;
  const Json* validation = nullptr;  // validate --json
  const Json* compare = nullptr;     // compare --json
  const Json* allan = nullptr;       // allan --json
  const Json* metrics = nullptr;     // metrics --json
  // A production line's verdict (gyrocal batch): {"pass", "reason", "limits": [{"figure", "unit",
  // "value", "min", "max", "margin", "pass"}]}, shown in the summary.
  const Json* verdict = nullptr;
  std::string command_line;
  std::vector<std::pair<std::string, std::string>> input_files;  // (path, SHA-256 hex)
  std::vector<std::string> warnings;                             // the run's own
  std::vector<std::pair<std::string, std::string>> texts;        // (title, the fit's own tables as text)
};

// The page. generated: its one line that may differ between runs of the same inputs (the time).
std::string calibration_report(const ReportInput& input, const std::string& generated);

// The SHA-256 of a file's bytes, streamed (hex); throws when it cannot be read.
std::string file_sha256(const std::string& path);

}  // namespace gyrocal
