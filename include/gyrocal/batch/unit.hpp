// One unit of a production line: its log calibrated by the spec's procedure, its figures of merit
// judged against the spec's limits, and its outputs made, all in memory.
//
// calibrate_unit never throws for a bad log: a log that cannot be read, a session the fit
// refuses, a serial that cannot be found are a unit that fails, with the reason. It writes
// nothing and touches no global state, so that many units run at once on one process's threads.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "gyrocal/batch/spec.hpp"
#include "gyrocal/core/json.hpp"

namespace gyrocal {

// A number the unit's record keeps, with its standard error when one is known.
struct UnitParameter {
  std::string name;  // with its unit: gyro_bias_x_dps, gyro_K_xy
  double value = 0;
  std::optional<double> standard_error;
  std::string unit;
};

// One limit's verdict. margin: how far inside the bound the value is, in the figure's unit
// (negative: outside); margin_sigma: the same in standard errors of the value, when it has one.
struct LimitVerdict {
  std::string figure, unit;
  double value = 0;
  std::optional<double> standard_error;
  double min = 0, max = 0;  // +-infinity when not bounded
  double margin = 0;
  std::optional<double> margin_sigma;
  bool pass = false;
};

struct UnitOutput {
  std::string file_name;  // within the unit's folder, named by the serial
  std::string kind;       // model, c_header, px4, ardupilot, report
  std::string text;
};

struct UnitResult {
  std::string log_path, input_sha256;
  std::size_t input_bytes = 0;
  std::string serial;  // empty when it could not be read
  bool pass = false;
  std::string reason;  // why it failed ("" when it passed): the failed limits, or the log's error
  std::vector<UnitParameter> parameters;
  std::vector<LimitVerdict> verdicts;
  std::vector<UnitOutput> outputs;
  std::vector<std::string> warnings;
  Json model;                                   // the model's JSON (null when none was fitted)
  double seconds = 0;                           // the unit's calibration time, of which:
  double read_s = 0, fit_s = 0, outputs_s = 0;  // reading the log (and its digest), the fit and figures, the outputs
};

// The SHA-256 of a file's bytes and their count; throws Error when it cannot be read.
std::pair<std::string, std::size_t> file_digest(const std::string& path);

// input_sha256: the log's digest when the caller has it already (file_digest), else computed.
UnitResult calibrate_unit(const BatchSpec& spec, const std::string& log_path, const std::string& input_sha256 = "");

// The verdict of one figure against one limit.
LimitVerdict judge(const LimitSpec& limit, double value, std::optional<double> standard_error);

// The serial of a log by spec.serial; throws Error saying why it cannot be found. header: the
// first lines of the file (comments of a CSV); column: the log's values of that column.
std::string serial_from_name(const SerialSource& source, const std::string& log_path);
std::string serial_from_header(const SerialSource& source, std::string_view head);

}  // namespace gyrocal
