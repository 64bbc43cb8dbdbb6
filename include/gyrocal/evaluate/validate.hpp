// Validation: models applied to the plateaus of a validation log (the paper's Tables 2 to 4).
//
// Each model compensates each plateau's mean raw output (as the paper compensated Table 2's
// means); the error is taken on the rotated axis against the plateau's true rate.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/models/model.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

// A model under a name, not owned: the caller keeps the model alive while it is used.
struct NamedModel {
  std::string name;
  const Model* model = nullptr;
};

struct ValidationRow {
  std::string model;
  std::size_t plateau = 0;  // index in the table
  int axis = 0;
  double rate_dps = 0;
  Eigen::Vector3d raw_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d true_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d compensated_dps = Eigen::Vector3d::Zero();
  double abs_error_dps = 0;  // |compensated - true| on the rotated axis
};

// temps_c: each plateau's mean temperature, for models with a thermal part (which are refused
// without it).
std::vector<ValidationRow> validate(const PlateauTable& plateaus,
                                    const std::vector<NamedModel>& models,
                                    const std::vector<double>* temps_c = nullptr);

// Flat array of records: model, axis, rate_dps, raw_dps[3], compensated_dps[3], abs_error_dps.
Json validation_to_json(const std::vector<ValidationRow>& rows);

// Mean absolute error of each model in the low band (|rate| <= low_band_dps) and above it, and
// the ratio of the first model's errors to each other model's (the paper's headline comparison).
struct BandError {
  std::string model;
  double low_dps = 0, high_dps = 0;
  std::size_t low_count = 0, high_count = 0;
};
std::vector<BandError> band_errors(const std::vector<ValidationRow>& rows, double low_band_dps = 5.0);

// Signs that a model fitted to these plateau means is not a gyro's calibration (a plan that did
// not match the log, a wrong log): one line for each axis whose output per deg/s of table rate
// is far from 1 (|scale - 1| > kScaleLimit, a MEMS gyro's scale error being a few percent), and
// one when the model's errors on the plateaus (RMS, deg/s) exceed kResidualLimit times the
// plateaus' median sample standard deviation and 1 deg/s. Empty when the fit looks like a gyro.
inline constexpr double kScaleLimit = 0.2;
inline constexpr double kResidualLimit = 10.0;
std::vector<std::string> plausibility_warnings(const Model& model, const PlateauTable& means);

}  // namespace gyrocal
