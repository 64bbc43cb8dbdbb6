#include "gyrocal/evaluate/validate.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/models/thermal.hpp"

namespace gyrocal {

std::vector<ValidationRow> validate(const PlateauTable& plateaus,
                                    const std::vector<NamedModel>& models,
                                    const std::vector<double>* temps_c) {
  std::vector<ValidationRow> rows;
  for (const NamedModel& m : models)
    if (m.model->thermal_correction() != nullptr && temps_c == nullptr)
      throw_at(plateaus.label(), 0,
               fmt::format("the model '{}' has a thermal part, and the plateau means carry no temperature: validate it "
                           "on the log (validate --log, whose temp column gives each plateau's), with validate "
                           "--thermal on a thermal session, or with --turn-deg",
                           m.name));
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
      r.compensated_dps = temps_c != nullptr ? rate_at_temperature_dps(*m.model, p.raw_dps, (*temps_c)[k])
                                             : m.model->rate_dps(p.raw_dps);
      if (!r.compensated_dps.allFinite())
        throw_at(
            plateaus.label(), 0,
            fmt::format("plateau {} ({} axis, {:+g} deg/s): the model '{}' gives a non-finite rate; the model does "
                        "not hold there (outside its range, or a damaged model file)",
                        k + 1, axis_letter(p.axis), p.rate_dps, m.name));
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

std::vector<std::string> plausibility_warnings(const Model& model, const PlateauTable& means) {
  std::vector<std::string> out;
  // The gyro's own scale on each axis: the slope of its output on that axis against the table
  // rate over that axis's plateaus (model-free, from the means).
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> rate, raw;
    for (const Plateau& p : means.rows)
      if (p.axis == axis) rate.push_back(p.rate_dps), raw.push_back(p.raw_dps[axis]);
    if (rate.size() < 2) continue;
    const Regression g = regress(rate, raw);
    if (std::isfinite(g.slope) && std::abs(g.slope - 1) > kScaleLimit)
      out.push_back(
          fmt::format("{}: the gyro's output on the {} axis is {:.4g} per deg/s of table rate (a MEMS gyro's "
                      "is within a few percent of 1): the plateau means do not look like a gyro on a rate "
                      "table; check the plan, the log and --lsb-per-dps",
                      means.label(), axis_letter(axis), g.slope));
  }
  double ss = 0;
  std::vector<double> sd;
  for (const Plateau& p : means.rows) {
    const double e = model.rate_dps(p.raw_dps)[p.axis] - p.rate_dps;
    ss += e * e;
    sd.push_back(p.raw_sd_dps[p.axis]);
  }
  if (!means.rows.empty()) {
    const double rms = std::sqrt(ss / static_cast<double>(means.rows.size()));
    const double noise = upper_median(sd);
    if (!(rms <= std::max(1.0, kResidualLimit * noise)))
      out.push_back(
          fmt::format("{}: the {} model's RMS error on its own plateaus is {:.4g} deg/s, far above the "
                      "plateaus' noise ({:.3g} deg/s median sample standard deviation): the model is not "
                      "fit for use",
                      means.label(), model.type(), rms, noise));
  }
  return out;
}

}  // namespace gyrocal
