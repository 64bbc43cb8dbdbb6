// validate --thermal: a thermal model on a session it was not fitted to. The residual bias drift
// per axis before and after (max minus min and RMS of 10 s means), and a plot of the bias against
// temperature with the model's curve and band, heating and cooling apart.
#pragma once

#include <string>

#include "gyrocal/core/json_fwd.hpp"
#include "gyrocal/models/thermal_fit.hpp"

namespace gyrocal {

struct ThermalCheck {
  DriftStats raw, compensated;
  std::size_t samples = 0;
  std::size_t outside = 0;  // samples (by their one-second means) outside the model's range
  double span_c = 0;
  std::vector<std::string> warnings;
};

// model must have a thermal part (a usage Error otherwise).
ThermalCheck check_thermal(const ThermalSeries& series, const Model& model);
std::string thermal_check_table(const ThermalCheck& check);
Json thermal_check_to_json(const ThermalCheck& check);

}  // namespace gyrocal
