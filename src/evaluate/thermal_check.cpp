#include "gyrocal/evaluate/thermal_check.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"

namespace gyrocal {

ThermalCheck check_thermal(const ThermalSeries& s, const Model& model) {
  const ThermalCorrection* c = model.thermal_correction();
  if (c == nullptr) throw_usage("validate --thermal: the model has no thermal part (fit one with fit --thermal)");
  const auto* thermal = dynamic_cast<const ThermalModel*>(&model);
  ThermalCheck out;
  out.samples = s.total_samples;
  out.span_c = s.max_temp_c - s.min_temp_c;
  out.raw = thermal_drift(s, nullptr, nullptr);
  out.compensated = thermal_drift(s, c, thermal != nullptr ? thermal->base() : nullptr);
  const std::vector<double> temps = lagged_temperatures(s, c->lag_s);
  double outside = 0;
  for (std::size_t k = 0; k < temps.size(); ++k)
    if (temps[k] < c->tmin_c || temps[k] > c->tmax_c) outside += s.samples[k];
  out.outside = static_cast<std::size_t>(outside);
  if (out.outside > 0)
    out.warnings.push_back(fmt::format(
        "{}: {} samples lie outside the model's range ({:g} to {:g} deg C) and were compensated at its ends", s.source,
        out.outside, c->tmin_c, c->tmax_c));
  return out;
}

std::string thermal_check_table(const ThermalCheck& c) {
  std::string s = fmt::format("bias drift over {} samples ({:.2f} deg C), 10 s means, deg/s\n", c.samples, c.span_c);
  s += fmt::format("{:>4}  {:>16}  {:>16}  {:>10}  {:>12}  {:>12}\n", "axis", "raw max - min", "comp. max - min",
                   "reduction", "raw RMS", "comp. RMS");
  for (int i = 0; i < 3; ++i) {
    const double r = c.raw.peak_to_peak_dps[i], p = c.compensated.peak_to_peak_dps[i];
    s += fmt::format("{:>4}  {:>16.5f}  {:>16.5f}  {:>9.1f}x  {:>12.5f}  {:>12.5f}\n", "xyz"[i], r, p,
                     p > 0 ? r / p : 0, c.raw.rms_dps[i], c.compensated.rms_dps[i]);
  }
  return s;
}

Json thermal_check_to_json(const ThermalCheck& c) {
  return {{"format", format_tag("thermal-check", 1)},
          {"samples", c.samples},
          {"span_c", c.span_c},
          {"samples_outside_range", c.outside},
          {"raw_drift_peak_to_peak_dps", to_json(c.raw.peak_to_peak_dps)},
          {"raw_drift_rms_dps", to_json(c.raw.rms_dps)},
          {"residual_drift_peak_to_peak_dps", to_json(c.compensated.peak_to_peak_dps)},
          {"residual_drift_rms_dps", to_json(c.compensated.rms_dps)}};
}

}  // namespace gyrocal
