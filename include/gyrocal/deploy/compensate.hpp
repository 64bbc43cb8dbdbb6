// Compensation of a whole log through a model, streaming: memory does not grow with the file.
//
// The output has the input's columns in the input's order, with gx, gy, gz replaced by the
// compensated rates (deg/s, written to 1e-6 deg/s); other columns are copied value for value.
// A model that reports its blind zone (table) adds the columns blind_x, blind_y, blind_z: 1 where
// that axis' output lay in the blind zone and its rate was reported as 0, else 0.
// A thermal model (models/thermal.hpp) takes each row's temp column (and t, for its lag): a log
// without temp is refused, and rows outside the model's range are compensated at its ends and
// counted in a warning.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "gyrocal/log/log.hpp"
#include "gyrocal/models/model.hpp"

namespace gyrocal {

struct CompensateOptions {
  LogReadOptions read;
  double resolution_dps = 1e-6;
  std::function<void(double fraction_done)> progress;
  void validate() const;  // a usage Error naming the first setting out of range
};

struct CompensateSummary {
  std::size_t rows = 0;
  std::size_t bytes_in = 0;
  std::vector<std::string> warnings;  // a thermal model's samples outside its range
};

CompensateSummary compensate_file(const Model& model,
                                  const std::string& in_path,
                                  const std::string& out_path,
                                  const CompensateOptions& options = {});

// In memory: a copy of log with gx, gy, gz compensated.
RateLog compensate_log(const Model& model, const RateLog& log);

// Samples in memory with one row per sample, as C arrays and numpy's (n, 3) arrays hold them:
// gyro_dps[3 r + i] is axis i of sample r. accel_mps2 (n x 3) is needed by a model that removes the
// gyro's g-sensitivity, temp_c (n) by a thermal model, t_s (n) by a thermal part with a lag; each may
// be null otherwise. An error names the row as "<array>:ROW" with rows counted from 1.
struct SampleRows {
  const double* gyro_dps = nullptr;
  const double* accel_mps2 = nullptr;
  const double* temp_c = nullptr;
  const double* t_s = nullptr;
  std::size_t n = 0;
};

// Compensates rows as compensate_file does each block of a log, by the same code, so that the rates
// are the same bits: rate_dps (n x 3, may not alias the input) gets the compensated rates, and
// accel_out_mps2 (n x 3, or null) the calibrated specific force of a model with an accelerometer
// part. threads: the cores used (0: all); the result does not depend on it (a thermal model's lag
// runs through the samples in order, on one core). The summary's warnings are a thermal model's
// samples outside its range.
CompensateSummary compensate_rows(
    const Model& model, const SampleRows& in, double* rate_dps, double* accel_out_mps2 = nullptr, unsigned threads = 0);

}  // namespace gyrocal
