#include "gyrocal/sim/device.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/builtin_data.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/units.hpp"

namespace gyrocal {

namespace {

// A per-axis field: one number for all three axes, or an array of three.
Eigen::Vector3d per_axis(const JsonObject& o, const std::string& key, double fallback, bool non_negative) {
  if (!o.has(key)) return Eigen::Vector3d::Constant(fallback);
  const Json& v = o.raw().at(key);
  Eigen::Vector3d out = v.is_number() ? Eigen::Vector3d::Constant(o.number(key)) : o.vector3(key);
  if (non_negative && (out.array() < 0).any()) o.fail(key, "numbers >= 0");
  return out;
}

std::vector<std::pair<double, double>> scale_table(const JsonObject& o, const std::string& key) {
  std::vector<std::pair<double, double>> table;
  if (!o.has(key)) return table;
  const Json& v = o.array(key);
  for (const Json& point : v) {
    if (!point.is_array() || point.size() != 2 || !point[0].is_number() || !point[1].is_number())
      o.fail(key, "an array of [rate_dps, factor] pairs");
    const double r = point[0].get<double>(), f = point[1].get<double>();
    if (!std::isfinite(r) || !std::isfinite(f) || !(f > 0)) o.fail(key, "finite rates and factors > 0");
    if (!table.empty() && !(r > table.back().first)) o.fail(key, "rates in ascending order");
    table.emplace_back(r, f);
  }
  return table;
}

}  // namespace

Eigen::Matrix3d DeviceProfile::mount_rotation() const {
  const Eigen::Vector3d theta = table.mount_misalignment_deg * kDegToRad;
  const double angle = theta.norm();
  if (angle == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix();
}

Eigen::Matrix3d DeviceProfile::linear_K() const { return gyro.scale_misalignment * mount_rotation(); }

namespace {

// rate_hz divides internal_hz a whole number of times (at least once).
bool whole_fraction(double rate_hz, double internal_hz) {
  const double ratio = internal_hz / rate_hz;
  return !(std::abs(ratio - std::round(ratio)) > 1e-9 || ratio < 1);
}

}  // namespace

DeviceProfile with_sample_rate(DeviceProfile device, double sample_rate_hz) {
  if (!(sample_rate_hz > 0)) throw_usage("--sample-rate-hz: the output rate must be > 0 Hz");
  if (!whole_fraction(sample_rate_hz, device.gyro.internal_rate_hz))
    throw_usage(fmt::format("--sample-rate-hz: {:g} Hz is not a whole fraction of the device's internal {:g} Hz",
                            sample_rate_hz, device.gyro.internal_rate_hz));
  device.gyro.sample_rate_hz = sample_rate_hz;
  return device;
}

DeviceProfile profile_from_json(const Json& doc, const std::string& source) {
  check_format(doc, "device", 1, source);
  JsonObject top(doc, source);
  DeviceProfile p;
  p.name = top.string("name");
  p.description = top.string_or("description", "");
  const JsonObject g = top.object("gyro");
  GyroSpec& s = p.gyro;
  s.bias_dps = g.vector3_or("bias_dps", Eigen::Vector3d::Zero());
  s.scale_misalignment = g.matrix3("scale_misalignment");
  if (std::abs(s.scale_misalignment.determinant()) < 1e-6) g.fail("scale_misalignment", "an invertible 3x3 matrix");
  const Eigen::Vector3d threshold = per_axis(g, "threshold_dps", 0, true);
  const Eigen::Vector3d band = per_axis(g, "threshold_band_dps", 0, true);
  const Eigen::Vector3d band_sd = per_axis(g, "band_gain_sd", 0, true);
  const Eigen::Vector3d band_corr = per_axis(g, "band_corr_s", 20, true);
  const Eigen::Vector3d asym = per_axis(g, "asymmetry", 0, false);
  const Eigen::Vector3d nl2 = per_axis(g, "nonlinearity_quadratic", 0, false);
  const Eigen::Vector3d nl3 = per_axis(g, "nonlinearity_cubic", 0, false);
  const char* table_keys[] = {"scale_table_x", "scale_table_y", "scale_table_z"};
  for (int i = 0; i < 3; ++i) {
    AxisResponse& a = s.axis[static_cast<std::size_t>(i)];
    a.threshold_dps = threshold[i];
    a.threshold_band_dps = band[i];
    a.band_gain_sd = band_sd[i];
    a.band_corr_s = band_corr[i];
    if (a.band_gain_sd > 0 && !(a.band_corr_s > 0)) g.fail("band_corr_s", "a number > 0");
    a.asymmetry = asym[i];
    a.nonlinearity_quadratic = nl2[i];
    a.nonlinearity_cubic = nl3[i];
    a.scale_table = scale_table(g, table_keys[i]);
  }
  s.noise_density_dps_rthz = per_axis(g, "noise_density_dps_rthz", 0, true);
  s.bias_instability_dps = per_axis(g, "bias_instability_dps", 0, true);
  s.bias_instability_min_corr_s = g.non_negative_or("bias_instability_min_corr_s", 1);
  s.bias_instability_max_corr_s = g.non_negative_or("bias_instability_max_corr_s", 3000);
  if (s.bias_instability_dps.maxCoeff() > 0 &&
      !(s.bias_instability_max_corr_s > s.bias_instability_min_corr_s && s.bias_instability_min_corr_s > 0))
    g.fail("bias_instability_max_corr_s", "0 < bias_instability_min_corr_s < bias_instability_max_corr_s");
  s.rate_random_walk_dps_rts = g.non_negative_or("rate_random_walk_dps_rts", 0);
  s.full_scale_dps = g.positive("full_scale_dps");
  s.lsb_per_dps = g.non_negative_or("lsb_per_dps", 0);
  s.lowpass_hz = g.non_negative_or("lowpass_hz", 0);
  s.internal_rate_hz = g.positive("internal_rate_hz");
  s.sample_rate_hz = g.positive("sample_rate_hz");
  if (!whole_fraction(s.sample_rate_hz, s.internal_rate_hz))
    g.fail("internal_rate_hz", "a whole multiple of sample_rate_hz");
  if (s.lowpass_hz >= 0.45 * s.internal_rate_hz) g.fail("lowpass_hz", "less than 0.45 internal_rate_hz");
  if (g.has("temperature")) {
    const JsonObject t = g.object("temperature");
    s.temp_start_c = t.number_or("start_c", 25);
    s.temp_rise_c = t.number_or("rise_c", 0);
    s.temp_time_constant_s = t.non_negative_or("time_constant_s", 600);
    if (!(s.temp_time_constant_s > 0)) t.fail("time_constant_s", "a number > 0");
    s.bias_tempco_dps_per_c = t.vector3_or("bias_tempco_dps_per_c", Eigen::Vector3d::Zero());
    s.scale_tempco_ppm_per_c = t.vector3_or("scale_tempco_ppm_per_c", Eigen::Vector3d::Zero());
    s.bias_curve_dps = t.vector3_or("bias_curve_dps", Eigen::Vector3d::Zero());
    s.bias_curve_width_c = t.non_negative_or("bias_curve_width_c", 30);
    if (!(s.bias_curve_width_c >= 1)) t.fail("bias_curve_width_c", "a number >= 1");
    s.mems_lag_s = t.non_negative_or("mems_lag_s", 0);
    s.temp_sensor_offset_c = t.number_or("sensor_offset_c", 0);
    s.temp_sensor_lsb_per_c = t.non_negative_or("sensor_lsb_per_c", 0);
  }
  if (g.has("g_sensitivity_dps_per_mps2")) s.g_sensitivity_dps_per_mps2 = g.matrix3("g_sensitivity_dps_per_mps2");
  if (top.has("accel")) {
    const JsonObject a = top.object("accel");
    AccelSpec& ac = p.accel;
    ac.present = true;
    ac.bias_mps2 = a.vector3_or("bias_mps2", Eigen::Vector3d::Zero());
    ac.scale_misalignment = a.has("scale_misalignment") ? a.matrix3("scale_misalignment") : Eigen::Matrix3d::Identity();
    if (std::abs(ac.scale_misalignment.determinant()) < 1e-6) a.fail("scale_misalignment", "an invertible 3x3 matrix");
    ac.noise_density_mps2_rthz = per_axis(a, "noise_density_mps2_rthz", 0, true);
    ac.full_scale_g = a.has("full_scale_g") ? a.positive("full_scale_g") : 2;
    ac.lsb_per_g = a.non_negative_or("lsb_per_g", 16384);
    ac.lowpass_hz = a.non_negative_or("lowpass_hz", 0);
    if (ac.lowpass_hz >= 0.45 * s.internal_rate_hz) a.fail("lowpass_hz", "less than 0.45 internal_rate_hz");
  }
  if (top.has("dlpf_modes")) {
    const Json& modes = top.array("dlpf_modes");
    for (std::size_t k = 0; k < modes.size(); ++k) {
      const JsonObject m(modes[k], source, fmt::format("dlpf_modes[{}]", k));
      DlpfMode d;
      d.mode = static_cast<int>(m.integer_in("mode", 0, 255));
      d.lowpass_hz = m.positive("lowpass_hz");
      d.internal_rate_hz = m.positive("internal_rate_hz");
      if (d.lowpass_hz >= 0.45 * d.internal_rate_hz) m.fail("lowpass_hz", "less than 0.45 internal_rate_hz");
      if (!whole_fraction(s.sample_rate_hz, d.internal_rate_hz))
        m.fail("internal_rate_hz", "a whole multiple of the gyro's sample_rate_hz");
      p.dlpf_modes.push_back(d);
    }
  }
  if (top.has("table")) {
    const JsonObject t = top.object("table");
    TableSpec& tb = p.table;
    tb.max_accel_dps2 = t.has("max_accel_dps2") ? t.positive("max_accel_dps2") : 1000;
    tb.rate_error_ppm = t.number_or("rate_error_ppm", 0);
    tb.rate_noise_dps = t.non_negative_or("rate_noise_dps", 0);
    tb.mount_misalignment_deg = t.vector3_or("mount_misalignment_deg", Eigen::Vector3d::Zero());
    tb.earth_rate_dph = t.non_negative_or("earth_rate_dph", 0);
    tb.latitude_deg = t.number_or("latitude_deg", 0);
    if (std::abs(tb.latitude_deg) > 90) t.fail("latitude_deg", "a latitude from -90 to 90 deg");
  }
  return p;
}

Json to_json(const DeviceProfile& p) {
  const GyroSpec& s = p.gyro;
  auto axes = [&](auto member) { return Json::array({s.axis[0].*member, s.axis[1].*member, s.axis[2].*member}); };
  Json g = {{"bias_dps", to_json(s.bias_dps)},
            {"scale_misalignment", to_json(s.scale_misalignment)},
            {"threshold_dps", axes(&AxisResponse::threshold_dps)},
            {"threshold_band_dps", axes(&AxisResponse::threshold_band_dps)},
            {"band_gain_sd", axes(&AxisResponse::band_gain_sd)},
            {"band_corr_s", axes(&AxisResponse::band_corr_s)},
            {"asymmetry", axes(&AxisResponse::asymmetry)},
            {"nonlinearity_quadratic", axes(&AxisResponse::nonlinearity_quadratic)},
            {"nonlinearity_cubic", axes(&AxisResponse::nonlinearity_cubic)},
            {"noise_density_dps_rthz", to_json(s.noise_density_dps_rthz)},
            {"bias_instability_dps", to_json(s.bias_instability_dps)},
            {"bias_instability_min_corr_s", s.bias_instability_min_corr_s},
            {"bias_instability_max_corr_s", s.bias_instability_max_corr_s},
            {"rate_random_walk_dps_rts", s.rate_random_walk_dps_rts},
            {"full_scale_dps", s.full_scale_dps},
            {"lsb_per_dps", s.lsb_per_dps},
            {"lowpass_hz", s.lowpass_hz},
            {"internal_rate_hz", s.internal_rate_hz},
            {"sample_rate_hz", s.sample_rate_hz},
            {"temperature",
             {{"start_c", s.temp_start_c},
              {"rise_c", s.temp_rise_c},
              {"time_constant_s", s.temp_time_constant_s},
              {"bias_tempco_dps_per_c", to_json(s.bias_tempco_dps_per_c)},
              {"scale_tempco_ppm_per_c", to_json(s.scale_tempco_ppm_per_c)}}}};
  // The thermal model's further terms, when the profile has them (older profiles read unchanged).
  Json& temp = g["temperature"];
  if (!s.bias_curve_dps.isZero()) {
    temp["bias_curve_dps"] = to_json(s.bias_curve_dps);
    temp["bias_curve_width_c"] = s.bias_curve_width_c;
  }
  if (s.mems_lag_s > 0) temp["mems_lag_s"] = s.mems_lag_s;
  if (s.temp_sensor_offset_c != 0) temp["sensor_offset_c"] = s.temp_sensor_offset_c;
  if (s.temp_sensor_lsb_per_c > 0) temp["sensor_lsb_per_c"] = s.temp_sensor_lsb_per_c;
  if (!s.g_sensitivity_dps_per_mps2.isZero()) g["g_sensitivity_dps_per_mps2"] = to_json(s.g_sensitivity_dps_per_mps2);
  const char* table_keys[] = {"scale_table_x", "scale_table_y", "scale_table_z"};
  for (int i = 0; i < 3; ++i) {
    const auto& table = s.axis[static_cast<std::size_t>(i)].scale_table;
    if (table.empty()) continue;
    Json points = Json::array();
    for (const auto& [r, f] : table) points.push_back(Json::array({r, f}));
    g[table_keys[i]] = points;
  }
  const TableSpec& t = p.table;
  Json table = {{"max_accel_dps2", t.max_accel_dps2}, {"rate_error_ppm", t.rate_error_ppm},
                {"rate_noise_dps", t.rate_noise_dps}, {"mount_misalignment_deg", to_json(t.mount_misalignment_deg)},
                {"earth_rate_dph", t.earth_rate_dph}, {"latitude_deg", t.latitude_deg}};
  Json doc = {{"format", format_tag("device", 1)},
              {"name", p.name},
              {"description", p.description},
              {"gyro", g},
              {"table", table}};
  if (p.accel.present) {
    const AccelSpec& a = p.accel;
    doc["accel"] = {{"bias_mps2", to_json(a.bias_mps2)},
                    {"scale_misalignment", to_json(a.scale_misalignment)},
                    {"noise_density_mps2_rthz", to_json(a.noise_density_mps2_rthz)},
                    {"full_scale_g", a.full_scale_g},
                    {"lsb_per_g", a.lsb_per_g},
                    {"lowpass_hz", a.lowpass_hz}};
  }
  if (!p.dlpf_modes.empty()) {
    Json modes = Json::array();
    for (const DlpfMode& d : p.dlpf_modes)
      modes.push_back({{"mode", d.mode}, {"lowpass_hz", d.lowpass_hz}, {"internal_rate_hz", d.internal_rate_hz}});
    doc["dlpf_modes"] = modes;
  }
  return doc;
}

DeviceProfile with_dlpf_mode(DeviceProfile device, int mode) {
  std::string known;
  for (const DlpfMode& d : device.dlpf_modes) {
    if (d.mode == mode) {
      device.gyro.lowpass_hz = d.lowpass_hz;
      device.gyro.internal_rate_hz = d.internal_rate_hz;
      return device;
    }
    known += fmt::format("{}{} ({:g} Hz)", known.empty() ? "" : ", ", d.mode, d.lowpass_hz);
  }
  if (known.empty())
    throw_usage(fmt::format("--dlpf-mode: device '{}' lists no filter modes; give --dlpf-hz instead", device.name));
  throw_usage(fmt::format("--dlpf-mode: device '{}' has no mode {}: expected one of {}", device.name, mode, known));
}

DeviceProfile with_lowpass(DeviceProfile device, double lowpass_hz) {
  if (!(lowpass_hz >= 0) || !(lowpass_hz < 0.45 * device.gyro.internal_rate_hz))
    throw_usage(
        fmt::format("--dlpf-hz: expected 0 (no filter) up to {:g} Hz, 0.45 of the device's internal rate "
                    "{:g} Hz, not {:g}",
                    0.45 * device.gyro.internal_rate_hz, device.gyro.internal_rate_hz, lowpass_hz));
  device.gyro.lowpass_hz = lowpass_hz;
  return device;
}

std::vector<std::string> builtin_device_names() {
  std::vector<std::string> names;
  for (const auto& [name, text] : builtin_data_texts())
    if (name.starts_with("devices/") && name.ends_with(".json"))
      names.emplace_back(name.substr(8, name.size() - 8 - 5));
  return names;
}

DeviceProfile load_device(const std::string& name_or_path) {
  for (const std::string& name : builtin_device_names())
    if (name == name_or_path) {
      const std::string source = "built-in device '" + name + "'";
      return profile_from_json(parse_json(std::string(builtin_data("devices/" + name + ".json")), source), source);
    }
  if (!std::filesystem::exists(name_or_path)) {
    std::string known;
    for (const auto& n : builtin_device_names()) known += (known.empty() ? "" : ", ") + n;
    throw_at(name_or_path, 0, "no such device profile: expected one of " + known + " or a profile JSON file");
  }
  return with_json_errors(name_or_path, [&] { return profile_from_json(read_json_file(name_or_path), name_or_path); });
}

}  // namespace gyrocal
