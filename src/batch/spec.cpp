// The production line's spec (gyrocal.batch/1): reading and checking it.
#include "gyrocal/batch/spec.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <regex>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/models/model.hpp"

namespace gyrocal {

namespace {

std::vector<LineProcedure> procs(std::initializer_list<LineProcedure> list) { return list; }

// The keys an object may have: anything else is a misspelling, refused rather than ignored.
void check_keys(const JsonObject& o, const std::set<std::string>& known) {
  for (const auto& item : o.raw().items())
    if (!known.contains(item.key()))
      throw Error(
          fmt::format("{}: {}: unknown key (known: {})", o.source(), o.where(item.key()), fmt::join(known, ", ")),
          ErrorKind::usage);
}

LineProcedure parse_procedure_name(const JsonObject& o) {
  const std::string name = o.string("procedure");
  for (LineProcedure p :
       {LineProcedure::multi_position, LineProcedure::ferraris, LineProcedure::rate_table, LineProcedure::thermal})
    if (name == to_string(p)) return p;
  o.fail("procedure", "multi-position, ferraris, rate-table or thermal");
}

SerialSource parse_serial(const JsonObject& o) {
  check_keys(o, {"from", "pattern", "key", "column"});
  SerialSource s;
  const std::string from = o.string("from");
  if (from == "file-name") {
    s.kind = SerialSource::Kind::file_name;
    s.pattern = o.string("pattern");
    try {
      const std::regex re(s.pattern, std::regex::ECMAScript);
      (void)re;
    } catch (const std::regex_error& e) {
      o.fail("pattern", fmt::format("a regular expression (ECMAScript): {}", e.what()));
    }
  } else if (from == "header") {
    s.kind = SerialSource::Kind::header;
    s.pattern = o.string("key");
  } else if (from == "column") {
    s.kind = SerialSource::Kind::column;
    s.pattern = o.string("column");
  } else {
    o.fail("from", "file-name (with pattern), header (with key) or column (with column)");
  }
  if (s.pattern.empty() || s.pattern.size() > 200)
    o.fail(from == "file-name" ? "pattern" : "key", "1 to 200 characters");
  return s;
}

LimitSpec parse_limit(const JsonObject& o, LineProcedure procedure) {
  check_keys(o, {"figure", "min", "max"});
  LimitSpec l;
  l.figure = o.string("figure");
  const FigureInfo* f = find_figure(l.figure);
  if (!f) {
    std::vector<std::string> names;
    for (const FigureInfo& g : batch_figures()) names.push_back(g.name);
    o.fail("figure", fmt::format("one of {}", fmt::join(names, ", ")));
  }
  if (std::find(f->procedures.begin(), f->procedures.end(), procedure) == f->procedures.end())
    o.fail("figure", fmt::format("a figure the {} procedure gives ({} is not one)", to_string(procedure), l.figure));
  if (!o.has("min") && !o.has("max")) o.fail("max", "a bound: min, max or both");
  if (o.has("min")) l.min = o.number("min");
  if (o.has("max")) l.max = o.number("max");
  if (!(l.min <= l.max)) o.fail("max", "a bound not below min");
  return l;
}

void parse_outputs(const JsonObject& o, BatchSpec& s) {
  check_keys(o, {"model", "c_header", "c_prefix", "px4", "ardupilot", "report"});
  const auto flag = [&](const std::string& key, bool fallback) {
    if (!o.has(key)) return fallback;
    if (!o.raw()[key].is_boolean()) o.fail(key, "true or false");
    return o.raw()[key].get<bool>();
  };
  s.write_model = flag("model", true);
  if (o.has("c_header")) {
    const Json& v = o.raw()["c_header"];
    if (v.is_boolean() && !v.get<bool>()) {
      s.c_header.reset();
    } else if (v.is_string()) {
      const auto n = kNumerics.find(v.get<std::string>());
      if (!n) o.fail("c_header", "f32, f64, q31 or false");
      s.c_header = *n;
    } else {
      o.fail("c_header", "f32, f64, q31 or false");
    }
  }
  s.c_prefix = o.string_or("c_prefix", s.c_prefix);
  s.write_px4 = flag("px4", false);
  s.write_ardupilot = flag("ardupilot", false);
  s.write_report = flag("report", false);
  if (s.c_header) check_c_prefix(s.c_prefix);
  if (s.write_px4 && s.procedure == LineProcedure::thermal)
    o.fail("px4",
           "false: PX4's thermal parameters name the gyro's device id, which differs per board (use gyrocal "
           "export --device-id on the unit's model)");
  if (s.c_header == Numeric::q31 && s.lsb_per_dps <= 0)
    o.fail("c_header", "f32 or f64, or q31 with the log's lsb_per_dps (the counts q31 takes)");
}

}  // namespace

std::string to_string(LineProcedure p) {
  switch (p) {
    case LineProcedure::multi_position:
      return "multi-position";
    case LineProcedure::ferraris:
      return "ferraris";
    case LineProcedure::rate_table:
      return "rate-table";
    case LineProcedure::thermal:
      return "thermal";
  }
  return "?";
}

bool valid_serial(std::string_view serial) {
  if (serial.empty() || serial.size() > 64 || serial.front() == '.') return false;
  return std::all_of(serial.begin(), serial.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
           c == '-';
  });
}

const std::vector<FigureInfo>& batch_figures() {
  using P = LineProcedure;
  static const std::vector<FigureInfo> figures = {
      {"gyro_bias_dps", "deg/s", "the gyro's largest bias |b_i| over the three axes",
       procs({P::multi_position, P::ferraris, P::rate_table})},
      {"gyro_scale_error_percent", "%", "the gyro's largest scale-factor error |K_ii - 1|",
       procs({P::multi_position, P::ferraris, P::rate_table})},
      {"gyro_cross_axis_percent", "%", "the gyro's largest cross-axis term |K_ij|, i != j",
       procs({P::multi_position, P::ferraris, P::rate_table})},
      {"accel_bias_mps2", "m/s^2", "the accelerometer's largest bias |b_a,i|", procs({P::multi_position, P::ferraris})},
      {"accel_scale_error_percent", "%", "the accelerometer's largest scale-factor error |K_a,ii - 1|",
       procs({P::multi_position, P::ferraris})},
      {"accel_cross_axis_percent", "%", "the accelerometer's largest cross-axis term |K_a,ij|, i != j",
       procs({P::multi_position, P::ferraris})},
      {"gyro_noise_density_dps_per_rthz", "deg/s/sqrt(Hz)",
       "the largest angle random walk N over the axes, read off the Allan deviation of the static part (IEEE Std 952)",
       procs({P::multi_position, P::ferraris, P::rate_table, P::thermal}), true},
      {"gyro_bias_instability_dps", "deg/s",
       "the largest bias instability B over the axes: the Allan deviation's minimum / 0.664 (IEEE Std 952)",
       procs({P::multi_position, P::ferraris, P::rate_table, P::thermal}), true},
      {"gyro_residual_rms_dps", "deg/s",
       "rate table: the largest RMS residual of the plateau means about the linear fit; thermal: the largest RMS of "
       "the compensated bias over the session",
       procs({P::rate_table, P::thermal})},
      {"gravity_residual_rms_mps2", "m/s^2", "the SD of the calibrated |f| over the poses about g",
       procs({P::multi_position, P::ferraris})},
      {"gyro_direction_rms_deg", "deg",
       "multi-position: the RMS error of the gravity direction carried between poses by the calibrated gyro",
       procs({P::multi_position})},
      {"gyro_thermal_drift_dps", "deg/s", "the largest peak-to-peak drift of the raw bias over the thermal session",
       procs({P::thermal})},
  };
  return figures;
}

const FigureInfo* find_figure(std::string_view name) {
  for (const FigureInfo& f : batch_figures())
    if (f.name == name) return &f;
  return nullptr;
}

BatchSpec parse_batch_spec(const std::string& text,
                           const std::string& source,
                           const std::string& base_dir,
                           bool load_plan) {
  const Json doc = parse_json(text, source);
  return with_json_errors(source, [&] {
    if (!doc.is_object()) throw Error(source + ": a spec is a JSON object", ErrorKind::usage);
    check_format(doc, "batch", 1, source);
    const JsonObject o(doc, source);
    check_keys(o, {"format", "name", "procedure", "plan", "model", "serial", "lsb_per_dps", "accel_lsb_per_g",
                   "full_scale_dps", "static", "outputs", "limits"});
    BatchSpec s;
    s.text = text;
    s.sha256 = sha256_hex(text);
    s.name = o.string_or("name", "");
    s.procedure = parse_procedure_name(o);
    if (s.procedure == LineProcedure::rate_table) {
      s.plan_path = o.string("plan");
      const std::filesystem::path p(s.plan_path);
      if (load_plan) s.plan = read_plan(p.is_absolute() ? s.plan_path : (std::filesystem::path(base_dir) / p).string());
    } else if (o.has("plan")) {
      o.fail("plan", fmt::format("no plan: a {} session needs none", to_string(s.procedure)));
    }
    s.model = o.string_or("model", "linear");
    if (s.procedure == LineProcedure::rate_table) {
      (void)find_model_type(s.model);
    } else if (s.model != "linear" && !(s.procedure == LineProcedure::thermal && s.model == "thermal")) {
      o.fail("model", fmt::format("linear: the model a {} session gives", to_string(s.procedure)));
    }
    s.serial = parse_serial(o.object("serial"));
    s.lsb_per_dps = o.non_negative_or("lsb_per_dps", 0);
    s.accel_lsb_per_g = o.non_negative_or("accel_lsb_per_g", 0);
    s.full_scale_dps = o.has("full_scale_dps") ? o.positive("full_scale_dps") : 250;
    if (o.has("static")) {
      const JsonObject st = o.object("static");
      check_keys(st, {"start_s", "end_s"});
      s.static_start_s = st.non_negative_or("start_s", 0);
      s.static_end_s = st.positive("end_s");
      if (!(s.static_end_s > s.static_start_s)) st.fail("end_s", "an end after start_s");
    }
    if (o.has("outputs")) parse_outputs(o.object("outputs"), s);
    const Json& limits = o.array("limits");
    if (limits.size() > 100) o.fail("limits", "at most 100 limits");
    std::set<std::string> seen;
    for (std::size_t i = 0; i < limits.size(); ++i) {
      if (!limits[i].is_object()) o.fail(fmt::format("limits[{}]", i), "an object {\"figure\": ..., \"max\": ...}");
      s.limits.push_back(parse_limit(JsonObject(limits[i], source, fmt::format("limits[{}]", i)), s.procedure));
      if (!seen.insert(s.limits.back().figure).second)
        o.fail(fmt::format("limits[{}]", i), "one limit per figure (give min and max in one)");
    }
    if (s.procedure == LineProcedure::rate_table) {
      for (const LimitSpec& l : s.limits)
        if (find_figure(l.figure)->needs_static && s.static_end_s <= 0)
          o.fail("static", fmt::format("the static part of a rate-table log ({} needs one): {{\"start_s\": ..., "
                                       "\"end_s\": ...}}",
                                       l.figure));
    }
    return s;
  });
}

BatchSpec read_batch_spec(const std::string& path) {
  const std::string text = read_text_file(path, std::size_t(1) << 20);
  return parse_batch_spec(text, path, std::filesystem::path(path).parent_path().string());
}

}  // namespace gyrocal
