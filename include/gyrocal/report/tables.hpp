// Terminal tables in the source paper's layout: the plateau means of one frame's series
// (Table 1), the raw means of the validation plateaus (Table 2), the compensated output on the
// rotated axis (Table 3), the absolute errors (Table 4), and the low/high band means of those
// errors with the ratio of the first model's to each other's (the paper's headline comparison).
#pragma once

#include <string>
#include <vector>

#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

// Table 1: the plateaus of table whose rotated axis is axis (0, 1, 2 for x, y, z).
std::string means_table(const PlateauTable& plateaus, int axis);

// Tables 2 to 4 of validate's rows for these models over these plateaus.
std::string validation_tables(const PlateauTable& plateaus,
                              const std::vector<NamedModel>& models,
                              const std::vector<ValidationRow>& rows);

// band_errors() as a table, with the ratios of the first model's errors to each other's.
std::string band_table(const std::vector<BandError>& bands, double low_band_dps = 5.0);

// The poses and turns of a hand-held fit as text tables for a person.
std::string handheld_report(const HandheldFit& fit);

}  // namespace gyrocal
