// One unit of a production line, calibrated in memory (batch/unit.hpp).
#include "gyrocal/batch/unit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <regex>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/models/thermal.hpp"
#include "gyrocal/models/thermal_fit.hpp"
#include "gyrocal/noise/allan.hpp"
#include "gyrocal/report/calibration_report.hpp"
#include "gyrocal/segment/segment.hpp"

namespace gyrocal {

namespace {

constexpr const char* kAxes = "xyz";

// The figures of one unit: value and standard error by name.
struct Figures {
  std::vector<std::pair<std::string, std::pair<double, std::optional<double>>>> values;
  std::vector<std::pair<std::string, std::string>> missing;  // figure, why it could not be had
  void set(const std::string& name, double value, std::optional<double> se = std::nullopt) {
    values.emplace_back(name, std::make_pair(value, se));
  }
  const std::pair<double, std::optional<double>>* find(const std::string& name) const {
    for (const auto& [n, v] : values)
      if (n == name) return &v;
    return nullptr;
  }
};

std::optional<double> finite_or_none(double v) { return std::isfinite(v) && v > 0 ? std::optional(v) : std::nullopt; }

// The largest |v_i| and its standard error.
void largest_abs(
    Figures& f, const std::string& name, const Eigen::Vector3d& v, const Eigen::Vector3d& sd, double scale) {
  Eigen::Index i = 0;
  v.cwiseAbs().maxCoeff(&i);
  f.set(name, std::abs(v[i]) * scale, finite_or_none(sd[i] * scale));
}

// Scale errors |K_ii - 1| and cross-axis terms |K_ij| of a matrix, largest of each.
void matrix_figures(Figures& f, const std::string& prefix, const Eigen::Matrix3d& K, const Eigen::Matrix3d& sd) {
  int si = 0, ci = 0, cj = 1;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(K(i, i) - 1) > std::abs(K(si, si) - 1)) si = i;
    for (int j = 0; j < 3; ++j)
      if (i != j && std::abs(K(i, j)) > std::abs(K(ci, cj))) ci = i, cj = j;
  }
  f.set(prefix + "_scale_error_percent", std::abs(K(si, si) - 1) * 100, finite_or_none(sd(si, si) * 100));
  f.set(prefix + "_cross_axis_percent", std::abs(K(ci, cj)) * 100, finite_or_none(sd(ci, cj) * 100));
}

void linear_parameters(std::vector<UnitParameter>& out, const LinearModel& m) {
  for (int i = 0; i < 3; ++i)
    out.push_back(
        {fmt::format("gyro_bias_{}_dps", kAxes[i]), m.bias_dps()[i], finite_or_none(m.bias_sd_dps[i]), "deg/s"});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      out.push_back({fmt::format("gyro_K_{}{}", kAxes[i], kAxes[j]), m.K()(i, j), finite_or_none(m.K_sd(i, j)), "1"});
  if (const AccelCorrection* a = m.accel_correction()) {
    for (int i = 0; i < 3; ++i)
      out.push_back({fmt::format("accel_bias_{}_mps2", kAxes[i]), a->bias_mps2[i],
                     finite_or_none(m.handheld.accel_bias_sd_mps2[i]), "m/s^2"});
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        out.push_back({fmt::format("accel_K_{}{}", kAxes[i], kAxes[j]), a->K(i, j),
                       finite_or_none(m.handheld.accel_K_sd(i, j)), "1"});
  }
}

void linear_figures(Figures& f, const LinearModel& m) {
  largest_abs(f, "gyro_bias_dps", m.bias_dps(), m.bias_sd_dps, 1);
  matrix_figures(f, "gyro", m.K(), m.K_sd);
  if (const AccelCorrection* a = m.accel_correction()) {
    largest_abs(f, "accel_bias_mps2", a->bias_mps2, m.handheld.accel_bias_sd_mps2, 1);
    matrix_figures(f, "accel", a->K, m.handheld.accel_K_sd);
  }
}

// N and B of each gyro axis over rows [first, last], by the overlapping Allan deviation.
void noise_figures(
    Figures& f, std::vector<UnitParameter>& params, const RateLog& log, std::size_t first, std::size_t last) {
  const std::size_t n = last >= first ? last - first + 1 : 0;
  if (n < 64) {
    for (const char* name : {"gyro_noise_density_dps_per_rthz", "gyro_bias_instability_dps"})
      f.missing.emplace_back(name, fmt::format("the static part holds {} samples; 64 or more are needed", n));
    return;
  }
  const std::vector<double>& t = log.t_s();
  const double tau0 = (t[last] - t[first]) / static_cast<double>(n - 1);
  double worst_n = -1, worst_b = -1;
  std::string why_n, why_b;
  for (int axis = 0; axis < 3; ++axis) {
    PhaseSeries x(tau0, 1);
    x.append(log.raw_dps(axis).data() + first, n);
    AllanOptions o;
    o.threads = 1;
    const NoiseTerms terms = noise_terms(allan_deviation(x, allan_clusters(n, "octave"), o));
    if (terms.white.value) {
      params.push_back({fmt::format("gyro_noise_density_{}_dps_per_rthz", kAxes[axis]), *terms.white.value,
                        std::nullopt, "deg/s/sqrt(Hz)"});
      worst_n = std::max(worst_n, *terms.white.value);
    } else {
      why_n = terms.white.note;
    }
    if (terms.bias_instability.value) {
      params.push_back({fmt::format("gyro_bias_instability_{}_dps", kAxes[axis]), *terms.bias_instability.value,
                        std::nullopt, "deg/s"});
      worst_b = std::max(worst_b, *terms.bias_instability.value);
    } else {
      why_b = terms.bias_instability.note;
    }
  }
  if (why_n.empty())
    f.set("gyro_noise_density_dps_per_rthz", worst_n);
  else
    f.missing.emplace_back("gyro_noise_density_dps_per_rthz", why_n);
  if (why_b.empty())
    f.set("gyro_bias_instability_dps", worst_b);
  else
    f.missing.emplace_back("gyro_bias_instability_dps", why_b);
}

// The rows of the spec's static window, or none.
std::optional<std::pair<std::size_t, std::size_t>> static_window(const BatchSpec& spec, const RateLog& log) {
  if (spec.static_end_s <= 0 || log.rows() == 0) return std::nullopt;
  const std::vector<double>& t = log.t_s();
  const auto lo = std::lower_bound(t.begin(), t.end(), t.front() + spec.static_start_s);
  const auto hi = std::upper_bound(t.begin(), t.end(), t.front() + spec.static_end_s);
  if (hi - lo < 2)
    throw Error(fmt::format("the static part {} to {} s holds no samples", spec.static_start_s, spec.static_end_s));
  return std::make_pair(static_cast<std::size_t>(lo - t.begin()), static_cast<std::size_t>(hi - t.begin()) - 1);
}

struct Fitted {
  std::unique_ptr<Model> model;
  std::unique_ptr<PlateauTable> means;
  std::unique_ptr<ThermalSeries> series;
};

Fitted calibrate_handheld(const BatchSpec& spec, const RateLog& log, UnitResult& r, Figures& f) {
  HandheldFitOptions o;
  o.procedure = spec.procedure == LineProcedure::ferraris ? ProcedureKind::ferraris : ProcedureKind::multi_position;
  o.full_scale_dps = spec.full_scale_dps;
  const StaticDetection detection = detect_static(log, o.detect);
  HandheldFit fit = fit_handheld(log, o, &detection);
  r.warnings.insert(r.warnings.end(), fit.warnings.begin(), fit.warnings.end());
  linear_parameters(r.parameters, fit.model);
  linear_figures(f, fit.model);
  f.set("gravity_residual_rms_mps2", fit.model.handheld.gravity_sd_after_mps2);
  if (o.procedure == ProcedureKind::multi_position) f.set("gyro_direction_rms_deg", fit.gyro_direction_rms_deg);
  if (const auto w = static_window(spec, log)) {
    noise_figures(f, r.parameters, log, w->first, w->second);
  } else if (!fit.detection.intervals.empty()) {
    const StaticInterval& rest = fit.detection.intervals.front();
    noise_figures(f, r.parameters, log, rest.first, rest.last);
  }
  return {std::make_unique<LinearModel>(fit.model), nullptr, nullptr};
}

Fitted calibrate_rate_table(const BatchSpec& spec, const RateLog& log, UnitResult& r, Figures& f) {
  SegmentOptions so;
  so.full_scale_dps = spec.full_scale_dps;
  SegmentResult seg = segment(log, &*spec.plan, so);
  r.warnings.insert(r.warnings.end(), seg.warnings.begin(), seg.warnings.end());
  const LinearModel line = fit_linear(seg.table);
  linear_parameters(r.parameters, line);
  linear_figures(f, line);
  f.set("gyro_residual_rms_dps", line.residual_rms_dps.maxCoeff());
  if (const auto w = static_window(spec, log)) noise_figures(f, r.parameters, log, w->first, w->second);
  Fitted out;
  out.means = std::make_unique<PlateauTable>(std::move(seg.table));
  if (spec.model == LinearModel::kType) {
    out.model = std::make_unique<LinearModel>(line);
  } else {
    FitData data;
    data.means = *out.means;
    out.model = find_model_type(spec.model).fit(data, Json::object());
  }
  return out;
}

Fitted calibrate_thermal(const BatchSpec& spec, const RateLog& log, UnitResult& r, Figures& f) {
  Fitted out;
  out.series = std::make_unique<ThermalSeries>(thermal_series(log));
  ThermalFit fit = fit_thermal(*out.series, ThermalFitOptions{}, nullptr);
  r.warnings.insert(r.warnings.end(), fit.report.warnings.begin(), fit.report.warnings.end());
  for (int i = 0; i < 3; ++i) {
    r.parameters.push_back({fmt::format("gyro_thermal_drift_{}_dps", kAxes[i]), fit.report.raw.peak_to_peak_dps[i],
                            std::nullopt, "deg/s"});
    r.parameters.push_back({fmt::format("gyro_thermal_residual_{}_dps", kAxes[i]), fit.report.compensated.rms_dps[i],
                            std::nullopt, "deg/s"});
  }
  f.set("gyro_thermal_drift_dps", fit.report.raw.peak_to_peak_dps.maxCoeff());
  f.set("gyro_residual_rms_dps", fit.report.compensated.rms_dps.maxCoeff());
  const auto w = static_window(spec, log);
  noise_figures(f, r.parameters, log, w ? w->first : 0, w ? w->second : log.rows() - 1);
  out.model = std::move(fit.model);
  return out;
}

std::string model_text(const Json& model) { return model.dump(2) + "\n"; }

void make_outputs(const BatchSpec& spec, UnitResult& r, const Fitted& fitted, const RateLog& log) {
  const Model& model = *fitted.model;
  const std::string model_name = r.serial + "-model.json";
  const std::string text = model_text(r.model);
  if (spec.write_model) r.outputs.push_back({model_name, "model", text});
  ExportOptions eo;
  eo.prefix = spec.c_prefix;
  eo.lsb_per_dps = spec.lsb_per_dps;
  eo.accel_lsb_per_g = spec.accel_lsb_per_g;
  eo.model_name = model_name;
  eo.model_sha256 = sha256_hex(text);
  if (spec.c_header) {
    eo.numeric = *spec.c_header;
    eo.header_name = r.serial + ".h";
    r.outputs.push_back({eo.header_name, "c_header", export_c_header(model, eo).text});
  }
  const auto params = [&](FlightStack stack, const char* ext) {
    ParameterFile p = export_parameters(model, stack, eo, r.serial);
    if (!p.dropped.empty())
      r.warnings.push_back(fmt::format("{}: the stack leaves a rate error of up to {:.3g} % of the rate",
                                       to_string(stack), p.dropped_percent));
    r.outputs.push_back({r.serial + ext, to_string(stack), p.text});
  };
  if (spec.write_px4) params(FlightStack::px4, ".params");
  if (spec.write_ardupilot) params(FlightStack::ardupilot, ".parm");
  if (spec.write_report) {
    ReportInput in;
    in.title = fmt::format("gyrocal unit {}{}", r.serial, spec.name.empty() ? "" : ", line " + spec.name);
    in.models.emplace_back(model_name, r.model);
    in.means = fitted.means.get();
    in.log = fitted.series ? nullptr : &log;
    in.thermal = fitted.series.get();
    in.log_name = r.log_path;
    in.warnings = r.warnings;
    in.input_files = {{r.log_path, r.input_sha256}};
    Json verdict = {{"pass", r.pass}, {"reason", r.reason}, {"limits", Json::array()}};
    for (const LimitVerdict& v : r.verdicts)
      verdict["limits"].push_back({{"figure", v.figure},
                                   {"unit", v.unit},
                                   {"value", v.value},
                                   {"min", v.min},
                                   {"max", v.max},
                                   {"margin", v.margin},
                                   {"pass", v.pass}});
    in.verdict = &verdict;
    in.command_line = "gyrocal batch (spec " + spec.sha256.substr(0, 12) + ")";
    r.outputs.push_back({r.serial + "-report.html", "report", calibration_report(in, "")});
  }
}

void judge_all(const BatchSpec& spec, const Figures& f, UnitResult& r) {
  std::vector<std::string> failed;
  for (const LimitSpec& l : spec.limits) {
    const auto* v = f.find(l.figure);
    if (!v) {
      std::string why = "not measured";
      for (const auto& [name, note] : f.missing)
        if (name == l.figure) why = note;
      failed.push_back(fmt::format("{}: {}", l.figure, why));
      continue;
    }
    r.verdicts.push_back(judge(l, v->first, v->second));
    const LimitVerdict& d = r.verdicts.back();
    if (!d.pass)
      failed.push_back(d.value > d.max
                           ? fmt::format("{} {:.6g} {} above its max {:.6g}", d.figure, d.value, d.unit, d.max)
                           : fmt::format("{} {:.6g} {} below its min {:.6g}", d.figure, d.value, d.unit, d.min));
  }
  for (const auto& [name, value] : f.values) {
    const FigureInfo* info = find_figure(name);
    r.parameters.push_back({name, value.first, value.second, info ? info->unit : ""});
  }
  r.pass = failed.empty();
  r.reason = fmt::format("{}", fmt::join(failed, "; "));
}

}  // namespace

std::pair<std::string, std::size_t> file_digest(const std::string& path) {
  const std::string sha = file_sha256(path);  // throws when the file cannot be read
  std::error_code ec;
  return {sha, static_cast<std::size_t>(std::filesystem::file_size(path, ec))};
}

LimitVerdict judge(const LimitSpec& limit, double value, std::optional<double> standard_error) {
  LimitVerdict v;
  v.figure = limit.figure;
  const FigureInfo* info = find_figure(limit.figure);
  v.unit = info ? info->unit : "";
  v.value = value;
  v.standard_error = standard_error;
  v.min = limit.min;
  v.max = limit.max;
  v.margin = std::min(value - limit.min, limit.max - value);
  if (standard_error && *standard_error > 0) v.margin_sigma = v.margin / *standard_error;
  v.pass = std::isfinite(value) && value >= limit.min && value <= limit.max;
  return v;
}

std::string serial_from_name(const SerialSource& source, const std::string& log_path) {
  const std::string name = std::filesystem::path(log_path).filename().string();
  std::smatch m;
  const std::regex re(source.pattern, std::regex::ECMAScript);
  if (!std::regex_search(name, m, re))
    throw Error(fmt::format("the file name {} does not match the serial pattern {}", name, source.pattern));
  return m.size() > 1 ? m[1].str() : m[0].str();
}

std::string serial_from_header(const SerialSource& source, std::string_view head) {
  std::size_t at = 0;
  while (at < head.size()) {
    std::size_t end = head.find('\n', at);
    if (end == std::string_view::npos) end = head.size();
    std::string_view line = head.substr(at, end - at);
    at = end + 1;
    if (line.empty() || line.front() != '#') continue;
    for (const char sep : {'=', ':'}) {
      const std::string key = source.pattern + sep;
      std::size_t k = line.find(key);
      while (k != std::string_view::npos) {
        const bool starts = k == 0 || line[k - 1] == ' ' || line[k - 1] == '#' || line[k - 1] == ',';
        if (starts) {
          std::size_t v = k + key.size();
          while (v < line.size() && line[v] == ' ') ++v;
          std::size_t e = v;
          while (e < line.size() && line[e] != ' ' && line[e] != ',' && line[e] != '\r') ++e;
          if (e > v) return std::string(line.substr(v, e - v));
        }
        k = line.find(key, k + 1);
      }
    }
  }
  throw Error(fmt::format("no comment line gives the serial as {}: VALUE or {}=VALUE", source.pattern, source.pattern));
}

UnitResult calibrate_unit(const BatchSpec& spec, const std::string& log_path, const std::string& input_sha256) {
  const auto started = std::chrono::steady_clock::now();
  UnitResult r;
  r.log_path = log_path;
  try {
    if (input_sha256.empty()) {
      std::tie(r.input_sha256, r.input_bytes) = file_digest(log_path);
    } else {
      r.input_sha256 = input_sha256;
      std::error_code ec;
      r.input_bytes = static_cast<std::size_t>(std::filesystem::file_size(log_path, ec));
    }
    if (spec.serial.kind == SerialSource::Kind::file_name) r.serial = serial_from_name(spec.serial, log_path);
    if (spec.serial.kind == SerialSource::Kind::header) {
      std::ifstream in(log_path, std::ios::binary);
      std::string head(8192, '\0');
      in.read(head.data(), static_cast<std::streamsize>(head.size()));
      head.resize(static_cast<std::size_t>(in.gcount()));
      r.serial = serial_from_header(spec.serial, head);
    }
    LogReadOptions read;
    read.gyro_lsb_per_dps = spec.lsb_per_dps;
    read.accel_lsb_per_g = spec.accel_lsb_per_g;
    read.threads = 1;
    read.notice = [&r](const std::string& message) { r.warnings.push_back(message); };
    const RateLog log = read_log(log_path, read);
    if (spec.serial.kind == SerialSource::Kind::column) {
      if (!log.has(spec.serial.pattern)) throw Error(fmt::format("the log has no column {}", spec.serial.pattern));
      const std::vector<double>& c = log.column(spec.serial.pattern);
      if (c.empty() || c.front() != std::floor(c.front()) || std::abs(c.front()) > 9e15 ||
          std::any_of(c.begin(), c.end(), [&](double v) { return v != c.front(); }))
        throw Error(fmt::format("the column {} holds no one whole number on every row", spec.serial.pattern));
      r.serial = fmt::format("{}", static_cast<long long>(c.front()));
    }
    if (!valid_serial(r.serial))
      throw Error(
          fmt::format("the serial '{}' cannot name a file (letters, digits, '.', '_', '-'; 1 to 64)", r.serial));
    const auto read_done = std::chrono::steady_clock::now();
    r.read_s = std::chrono::duration<double>(read_done - started).count();
    Figures f;
    Fitted fitted = spec.procedure == LineProcedure::rate_table ? calibrate_rate_table(spec, log, r, f)
                    : spec.procedure == LineProcedure::thermal  ? calibrate_thermal(spec, log, r, f)
                                                                : calibrate_handheld(spec, log, r, f);
    r.model = fitted.model->to_json();
    judge_all(spec, f, r);
    const auto fit_done = std::chrono::steady_clock::now();
    r.fit_s = std::chrono::duration<double>(fit_done - read_done).count();
    make_outputs(spec, r, fitted, log);
    r.outputs_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - fit_done).count();
  } catch (const std::exception& e) {
    r.pass = false;
    r.reason = e.what();
    r.verdicts.clear();
    r.outputs.clear();
    if (!valid_serial(r.serial)) r.serial.clear();
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return r;
}

}  // namespace gyrocal
