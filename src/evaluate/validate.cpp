#include "gyrocal/evaluate/validate.hpp"

#include <algorithm>
#include <cmath>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/json.hpp"

namespace gyrocal {

std::vector<ValidationRow> validate(const PlateauTable& plateaus, const std::vector<NamedModel>& models) {
  std::vector<ValidationRow> rows;
  for (const NamedModel& m : models)
    for (std::size_t k = 0; k < plateaus.rows.size(); ++k) {
      const Plateau& p = plateaus.rows[k];
      ValidationRow r;
      r.model = m.name;
      r.plateau = k;
      r.axis = p.axis;
      r.rate_dps = p.rate_dps;
      r.raw_dps = p.raw_dps;
      r.true_dps = p.true_dps;
      r.compensated_dps = m.model->rate_dps(p.raw_dps);
      r.abs_error_dps = std::abs(r.compensated_dps[p.axis] - p.true_dps[p.axis]);
      rows.push_back(r);
    }
  return rows;
}

Json validation_to_json(const std::vector<ValidationRow>& rows) {
  Json out = Json::array();
  for (const ValidationRow& r : rows)
    out.push_back({{"model", r.model},
                   {"axis", axis_name(r.axis)},
                   {"rate_dps", r.rate_dps},
                   {"raw_dps", to_json(r.raw_dps)},
                   {"compensated_dps", to_json(r.compensated_dps)},
                   {"abs_error_dps", r.abs_error_dps}});
  return out;
}

std::vector<BandError> band_errors(const std::vector<ValidationRow>& rows, double low_band_dps) {
  std::vector<BandError> bands;
  for (const ValidationRow& r : rows) {
    auto it = std::find_if(bands.begin(), bands.end(), [&](const BandError& b) { return b.model == r.model; });
    if (it == bands.end()) {
      bands.push_back({r.model});
      it = bands.end() - 1;
    }
    if (std::abs(r.rate_dps) <= low_band_dps) {
      it->low_dps += r.abs_error_dps;
      ++it->low_count;
    } else {
      it->high_dps += r.abs_error_dps;
      ++it->high_count;
    }
  }
  for (BandError& b : bands) {
    if (b.low_count) b.low_dps /= static_cast<double>(b.low_count);
    if (b.high_count) b.high_dps /= static_cast<double>(b.high_count);
  }
  return bands;
}

}  // namespace gyrocal
