// The Allan results as JSON, as a terminal table and as the calibration tools' imu.yaml.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/noise/allan.hpp"

namespace gyrocal {

namespace {

// Units of one sensor: names for keys and for people, and the conversions the field uses.
struct Units {
  std::string rate, key;  // "deg/s", "dps"
  bool gyro;
};
Units units_of(const AllanColumn& c) {
  return c.accelerometer ? Units{"m/s^2", "mps2", false} : Units{"deg/s", "dps", true};
}

Json opt(const std::optional<double>& v, double scale = 1.0) { return v ? Json(*v * scale) : Json(nullptr); }

}  // namespace

Json allan_to_json(const std::vector<AllanColumn>& columns) {
  Json out = Json::object();
  for (const AllanColumn& c : columns) {
    const Units u = units_of(c);
    Json j = {{"unit", u.rate}, {"rate_hz", c.rate_hz}, {"samples", c.samples}, {"kind", "overlapping"}};
    auto curve = [&](const std::vector<AllanPoint>& pts, const std::string& prefix, const std::string& dev_name) {
      Json tau = Json::array(), dev = Json::array(), lo = Json::array(), hi = Json::array(), edf = Json::array(),
           alpha = Json::array();
      for (const AllanPoint& p : pts) {
        tau.push_back(p.tau_s);
        dev.push_back(p.dev);
        lo.push_back(p.dev_low);
        hi.push_back(p.dev_high);
        edf.push_back(p.edf);
        alpha.push_back(p.alpha);
      }
      j[prefix + "tau_s"] = tau;
      j[dev_name] = dev;
      j[dev_name + "_low"] = lo;
      j[dev_name + "_high"] = hi;
      j[prefix + "edf"] = edf;
      j[prefix + "noise_alpha"] = alpha;
    };
    curve(c.adev, "", "adev");
    if (c.extra_kind == AllanKind::plain) curve(c.extra, "plain_", "plain_adev");
    if (c.extra_kind == AllanKind::modified) curve(c.extra, "modified_", "mdev");
    const NoiseTerms& t = c.terms;
    Json notes = Json::array();
    auto note = [&](const char* term, const NoiseReading& r) {
      if (!r.note.empty()) notes.push_back(std::string(term) + ": " + r.note);
    };
    note("quantisation", t.quantization);
    note("white noise", t.white);
    note("bias instability", t.bias_instability);
    note("random walk", t.random_walk);
    note("ramp", t.ramp);
    if (!t.fit_note.empty()) notes.push_back("fit: " + t.fit_note);
    if (u.gyro) {
      j["quantization_deg"] = opt(t.quantization.value);
      j["noise_density_dps_rthz"] = opt(t.white.value);
      j["noise_density_rad_s_rthz"] = opt(t.white.value, kDegToRad);
      j["angle_random_walk_deg_rth"] = opt(t.white.value, 60.0);
      j["bias_instability_dps"] = opt(t.bias_instability.value);
      j["bias_instability_dph"] = opt(t.bias_instability.value, kDphPerDps);
      j["rate_random_walk_dps_rts"] = opt(t.random_walk.value);
      j["rate_random_walk_dph_rth"] = opt(t.random_walk.value, kDphRthPerDpsRts);
      j["rate_random_walk_rad_s2_rthz"] = opt(t.random_walk.value, kDegToRad);
      j["rate_ramp_dps2"] = opt(t.ramp.value);
      j["rate_ramp_dph2"] = opt(t.ramp.value, kDph2PerDps2);
      j["fit"] = {{"quantization_deg", t.fit_quantization},
                  {"noise_density_dps_rthz", t.fit_white},
                  {"bias_instability_dph", t.fit_bias_instability * kDphPerDps},
                  {"rate_random_walk_dps_rts", t.fit_random_walk},
                  {"rate_ramp_dps2", t.fit_ramp},
                  {"from_tau_s", t.fit_from_tau_s},
                  {"to_tau_s", t.fit_to_tau_s}};
    } else {
      j["quantization_mps"] = opt(t.quantization.value);
      j["noise_density_mps2_rthz"] = opt(t.white.value);
      j["velocity_random_walk_mps_rth"] = opt(t.white.value, 60.0);
      j["bias_instability_mps2"] = opt(t.bias_instability.value);
      j["bias_instability_ug"] = opt(t.bias_instability.value, 1e6 / kStandardGravity);
      j["random_walk_mps3_rthz"] = opt(t.random_walk.value);
      j["ramp_mps3"] = opt(t.ramp.value);
      j["fit"] = {{"quantization_mps", t.fit_quantization},
                  {"noise_density_mps2_rthz", t.fit_white},
                  {"bias_instability_mps2", t.fit_bias_instability},
                  {"random_walk_mps3_rthz", t.fit_random_walk},
                  {"ramp_mps3", t.fit_ramp},
                  {"from_tau_s", t.fit_from_tau_s},
                  {"to_tau_s", t.fit_to_tau_s}};
    }
    j["bias_instability_tau_s"] = t.bias_instability.value ? Json(t.bias_instability.tau_s) : Json(nullptr);
    j["bias_instability_upper_bound"] = t.bias_instability.upper_bound;
    j["notes"] = notes;
    out[c.name] = j;
  }
  return out;
}

std::string allan_table(const std::vector<AllanColumn>& columns) {
  if (columns.empty()) return "";
  std::string s = "Overlapping Allan deviation (1 sigma interval from the equivalent degrees of freedom)\n";
  s += fmt::format("  {:>12}", "tau_s");
  for (const AllanColumn& c : columns) s += fmt::format(" {:>34}", fmt::format("{} ({})", c.name, units_of(c).rate));
  s += "\n";
  std::vector<double> taus;
  for (const AllanColumn& c : columns)
    for (const AllanPoint& p : c.adev) taus.push_back(p.tau_s);
  std::sort(taus.begin(), taus.end());
  taus.erase(std::unique(taus.begin(), taus.end()), taus.end());
  // Each column's points by tau (the first of equal taus), so that a row costs a search per column.
  std::vector<std::vector<std::pair<double, std::size_t>>> by_tau(columns.size());
  for (std::size_t k = 0; k < columns.size(); ++k) {
    for (std::size_t i = 0; i < columns[k].adev.size(); ++i) by_tau[k].emplace_back(columns[k].adev[i].tau_s, i);
    std::stable_sort(by_tau[k].begin(), by_tau[k].end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
  }
  for (double tau : taus) {
    s += fmt::format("  {:>12.6g}", tau);
    for (std::size_t k = 0; k < columns.size(); ++k) {
      const auto it = std::lower_bound(by_tau[k].begin(), by_tau[k].end(), tau,
                                       [](const auto& a, double t) { return a.first < t; });
      if (it == by_tau[k].end() || it->first != tau) {
        s += fmt::format(" {:>34}", "-");
        continue;
      }
      const AllanPoint& p = columns[k].adev[it->second];
      s += fmt::format(" {:>34}", fmt::format("{:.4e} [{:.3e}, {:.3e}]", p.dev, p.dev_low, p.dev_high));
    }
    s += "\n";
  }
  auto value = [](const NoiseReading& r, double scale, const char* spec) {
    return r.value ? fmt::format(fmt::runtime(spec), *r.value * scale) : std::string("-");
  };
  s += "\nNoise terms (IEEE Std 952), read off the curve; the weighted fit of the whole model in brackets\n";
  for (const AllanColumn& c : columns) {
    const NoiseTerms& t = c.terms;
    s += fmt::format("  {} ({} samples at {:g} Hz, {:.3g} h):\n", c.name, c.samples, c.rate_hz,
                     static_cast<double>(c.samples) / c.rate_hz / kSecondsPerHour);
    if (!c.accelerometer) {
      s += fmt::format(
          "    noise density        {} deg/s/sqrt(Hz) = {} rad/s/sqrt(Hz); angle random walk {} deg/sqrt(h)  [{:.4g} "
          "deg/s/sqrt(Hz)]\n",
          value(t.white, 1, "{:.4g}"), value(t.white, kDegToRad, "{:.4g}"), value(t.white, kRtHzPerRtH, "{:.4g}"),
          t.fit_white);
      s += fmt::format("    bias instability     {}{} deg/h at tau {:g} s  [{:.4g} deg/h]\n",
                       t.bias_instability.upper_bound ? "< " : "", value(t.bias_instability, kDphPerDps, "{:.4g}"),
                       t.bias_instability.tau_s, t.fit_bias_instability * kDphPerDps);
      s += fmt::format("    rate random walk     {} deg/s/sqrt(s) = {} deg/h/sqrt(h)  [{:.4g} deg/s/sqrt(s)]\n",
                       value(t.random_walk, 1, "{:.4g}"), value(t.random_walk, kDphRthPerDpsRts, "{:.4g}"),
                       t.fit_random_walk);
      s += fmt::format("    quantisation         {} deg  [{:.4g} deg]; rate ramp {} deg/s^2  [{:.4g} deg/s^2]\n",
                       value(t.quantization, 1, "{:.4g}"), t.fit_quantization, value(t.ramp, 1, "{:.4g}"), t.fit_ramp);
    } else {
      s += fmt::format(
          "    noise density        {} m/s^2/sqrt(Hz); velocity random walk {} m/s/sqrt(h)  [{:.4g} m/s^2/sqrt(Hz)]\n",
          value(t.white, 1, "{:.4g}"), value(t.white, kRtHzPerRtH, "{:.4g}"), t.fit_white);
      s += fmt::format("    bias instability     {}{} m/s^2 = {} ug at tau {:g} s  [{:.4g} m/s^2]\n",
                       t.bias_instability.upper_bound ? "< " : "", value(t.bias_instability, 1, "{:.4g}"),
                       value(t.bias_instability, 1e6 / kStandardGravity, "{:.4g}"), t.bias_instability.tau_s,
                       t.fit_bias_instability);
      s += fmt::format("    random walk          {} m/s^3/sqrt(Hz)  [{:.4g}]\n", value(t.random_walk, 1, "{:.4g}"),
                       t.fit_random_walk);
      s += fmt::format("    quantisation         {} m/s  [{:.4g} m/s]; ramp {} m/s^3  [{:.4g} m/s^3]\n",
                       value(t.quantization, 1, "{:.4g}"), t.fit_quantization, value(t.ramp, 1, "{:.4g}"), t.fit_ramp);
    }
    for (const auto& [term, r] : {std::pair<const char*, const NoiseReading*>{"white noise", &t.white},
                                  {"bias instability", &t.bias_instability},
                                  {"random walk", &t.random_walk},
                                  {"quantisation", &t.quantization},
                                  {"ramp", &t.ramp}})
      if (!r->note.empty()) s += fmt::format("    note, {}: {}\n", term, r->note);
    if (!t.fit_note.empty()) s += fmt::format("    note, fit: {}\n", t.fit_note);
  }
  return s;
}

std::string kalibr_imu_yaml(const std::vector<AllanColumn>& columns,
                            const std::string& topic,
                            bool strict,
                            std::vector<std::string>* warnings) {
  // Kalibr reads the four noise values of both sensors: a file with the gyro's alone is refused.
  if (std::none_of(columns.begin(), columns.end(), [](const AllanColumn& c) { return c.accelerometer; }))
    throw Error(
        "the noise file of camera-IMU calibration holds the accelerometer's noise density and random walk beside the "
        "gyro's, and its readers require all four: the log has no ax,ay,az; record the accelerometer with the gyro "
        "(or keep --json for the gyro's terms)");
  struct Sensor {
    bool accel;
    const char* density_key;
    const char* walk_key;
    const char* density_unit;
    const char* walk_unit;
    double scale;
  };
  std::string s =
      "# IMU noise parameters for camera-IMU calibration, written by gyrocal allan from the Allan\n"
      "# deviation of a static log: the largest value over the axes; continuous-time densities.\n";
  double rate_hz = 0;
  for (const Sensor& sensor : {Sensor{true, "accelerometer_noise_density", "accelerometer_random_walk",
                                      "m/s^2/sqrt(Hz)", "m/s^3/sqrt(Hz)", 1.0},
                               Sensor{false, "gyroscope_noise_density", "gyroscope_random_walk", "rad/s/sqrt(Hz)",
                                      "rad/s^2/sqrt(Hz)", kDegToRad}}) {
    double density = 0, walk = 0;
    std::string axes;
    bool any = false, walk_bound = false;
    for (const AllanColumn& c : columns) {
      if (c.accelerometer != sensor.accel) continue;
      any = true;
      rate_hz = c.rate_hz;
      const double n = c.terms.white.value ? *c.terms.white.value : c.terms.fit_white;
      double k = c.terms.random_walk.value ? *c.terms.random_walk.value : c.terms.fit_random_walk;
      if (!(n > 0))
        throw Error(c.name +
                    ": the log shows no white-noise stretch and the fit gives it no weight; cannot write the "
                    "noise density");
      bool bound = false;
      if (!(k > 0)) {
        if (strict || c.adev.empty())
          throw Error(c.name +
                      ": the log is too short to show the random walk (no +1/2 slope, none in the fit); record "
                      "a longer static log for the noise file");
        // A random walk K adds K sqrt(tau / 3) to the deviation (IEEE Std 952, Table 1), which cannot
        // exceed the upper end of the interval at the longest tau: K <= dev_high sqrt(3 / tau).
        const AllanPoint& last = c.adev.back();
        k = last.dev_high * std::sqrt(3.0 / last.tau_s);
        bound = true;
        if (warnings)
          warnings->push_back(fmt::format(
              "{}: the log shows no random walk (no +1/2 slope, none in the fit); the noise file gets the upper "
              "bound {:.4e} {} consistent with the deviation at the longest tau ({:g} s), marked as a bound "
              "(--strict refuses instead)",
              c.name, k * sensor.scale, sensor.walk_unit, last.tau_s));
      }
      density = std::max(density, n * sensor.scale);
      if (k * sensor.scale > walk) walk = k * sensor.scale, walk_bound = bound;  // the value written is this axis'

      axes += fmt::format("#   {}: density {:.4e}, random walk {:.4e}{}\n", c.name, n * sensor.scale, k * sensor.scale,
                          bound ? " (an upper bound: the log shows no random walk)"
                                : (c.terms.random_walk.value ? "" : " (random walk from the model fit)"));
    }
    if (!any) continue;
    if (walk_bound)
      axes += fmt::format("# {}: an upper bound from the longest tau of a log too short to show the random walk\n",
                          sensor.walk_key);
    s += fmt::format("{}{}: {:.6e}   # {}\n{}: {:.6e}   # {}\n", axes, sensor.density_key, density, sensor.density_unit,
                     sensor.walk_key, walk, sensor.walk_unit);
  }
  s += topic.empty() ? "rostopic: /imu0   # a placeholder: the log is no ROS bag; the topic your calibration reads\n"
                     : fmt::format("rostopic: {}\n", topic);
  s += fmt::format("update_rate: {:g}   # Hz\n", rate_hz);
  return s;
}

}  // namespace gyrocal
