// Validation: models applied to the plateaus of a validation log (the paper's Tables 2 to 4).
//
// Each model compensates each plateau's mean raw output (as the paper compensated Table 2's
// means); the error is taken on the rotated axis against the plateau's true rate.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "gyrocal/model.hpp"
#include "gyrocal/plateau.hpp"

namespace gyrocal {

struct NamedModel {
  std::string name;
  std::shared_ptr<const Model> model;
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

std::vector<ValidationRow> validate(const PlateauTable& plateaus, const std::vector<NamedModel>& models);

// Flat array of records: model, axis, rate_dps, raw_dps[3], compensated_dps[3], abs_error_dps.
Json validation_to_json(const std::vector<ValidationRow>& rows);

// Terminal tables in the paper's layout: raw means (Table 2), compensated output on the rotated
// axis (Table 3), absolute errors (Table 4).
std::string validation_tables(const PlateauTable& plateaus, const std::vector<NamedModel>& models,
                              const std::vector<ValidationRow>& rows);

// Mean absolute error of each model in the low band (|rate| <= low_band_dps) and above it, and
// the ratio of the first model's errors to each other model's (the paper's headline comparison).
struct BandError {
  std::string model;
  double low_dps = 0, high_dps = 0;
  std::size_t low_count = 0, high_count = 0;
};
std::vector<BandError> band_errors(const std::vector<ValidationRow>& rows, double low_band_dps = 5.0);
std::string band_table(const std::vector<BandError>& bands, double low_band_dps = 5.0);

// The paper's Table 1: the plateau means of one frame's series.
std::string means_table(const PlateauTable& plateaus, int axis);

}  // namespace gyrocal
