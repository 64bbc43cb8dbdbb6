// gyrocal report's page (include/gyrocal/report/calibration_report.hpp).
#include "gyrocal/report/calibration_report.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <map>
#include <memory>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/core/version.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/models/thermal.hpp"
#include "gyrocal/report/html.hpp"
#include "gyrocal/segment/static_detect.hpp"

namespace gyrocal {

namespace {

constexpr const char* kAxes = "xyz";

// A member of an input's JSON of the type the page needs, or the fallback: the page reads files
// of any shape, and a key of another type is left out, not a failure.
std::string str_of(const Json& o, const char* key, const std::string& fallback) {
  return o.is_object() && o.contains(key) && o[key].is_string() ? o[key].get<std::string>() : fallback;
}
double num_of(const Json& o, const char* key, double fallback) {
  return o.is_object() && o.contains(key) && o[key].is_number() ? o[key].get<double>() : fallback;
}
bool bool_of(const Json& o, const char* key) {
  return o.is_object() && o.contains(key) && o[key].is_boolean() && o[key].get<bool>();
}

// The unit a key's suffix names (gyrocal's naming: bias_dps, bias_sd_mps2, lag_s, tmin_c).
std::string unit_of(const std::string& key) {
  static const std::vector<std::pair<std::string, std::string>> kUnits{{"_dps_per_mps2", "deg/s per m/s^2"},
                                                                       {"_rad_s2_rthz", "rad/s^2/sqrt(Hz)"},
                                                                       {"_rad_s_rthz", "rad/s/sqrt(Hz)"},
                                                                       {"_mps2_rthz", "m/s^2/sqrt(Hz)"},
                                                                       {"_mps3_rthz", "m/s^3/sqrt(Hz)"},
                                                                       {"_dps_rthz", "deg/s/sqrt(Hz)"},
                                                                       {"_dps_rts", "deg/s/sqrt(s)"},
                                                                       {"_dph_rth", "deg/h/sqrt(h)"},
                                                                       {"_deg_rth", "deg/sqrt(h)"},
                                                                       {"_mps_rth", "m/s/sqrt(h)"},
                                                                       {"_dps2", "deg/s^2"},
                                                                       {"_dph2", "deg/h^2"},
                                                                       {"_mps3", "m/s^3"},
                                                                       {"_mps2", "m/s^2"},
                                                                       {"_mps", "m/s"},
                                                                       {"_dps", "deg/s"},
                                                                       {"_dph", "deg/h"},
                                                                       {"_deg", "deg"},
                                                                       {"_ug", "ug"},
                                                                       {"_hz", "Hz"},
                                                                       {"_c", "deg C"},
                                                                       {"_s", "s"}};
  for (const auto& [suffix, unit] : kUnits)
    if (key.size() > suffix.size() && key.ends_with(suffix)) return unit;
  return "";
}

// The standard error's key in a model's "fit" for a parameter at path (bias_dps -> bias_sd_dps,
// K -> K_sd, accel.K -> accel_K_sd).
std::string sd_key(const std::string& path) {
  std::string flat = path;
  std::replace(flat.begin(), flat.end(), '.', '_');
  for (const char* suffix : {"_dps_per_mps2", "_dps", "_mps2"}) {
    const std::string s(suffix);
    if (flat.ends_with(s)) return flat.substr(0, flat.size() - s.size()) + "_sd" + s;
  }
  return flat + "_sd";
}

struct ParameterRows {
  HtmlTable table;
  const Json* fit = nullptr;
  const Json* siblings = nullptr;
  void add(const std::string& name, const std::string& unit, double v, const Json* sd) {
    table.rows.push_back({text_cell(name), number_cell(v, 8),
                          sd && sd->is_number() ? number_cell(sd->get<double>(), 3) : text_cell(""), text_cell(unit)});
  }
  // The numbers at path (a number, a vector, a matrix) with their standard errors where the fit has
  // them; unit: the one the key that named them carries.
  void walk(const Json& value, const std::string& path, const Json* sd, const std::string& unit) {
    if (value.is_number()) {
      add(path, unit, value.get<double>(), sd);
      return;
    }
    if (value.is_array()) {
      if (value.size() > 64) {
        table.rows.push_back(
            {text_cell(path), text_cell(fmt::format("{} values", value.size())), text_cell(""), text_cell(unit)});
        return;
      }
      for (std::size_t i = 0; i < value.size(); ++i)
        walk(value[i], fmt::format("{}[{}]", path, i), sd && sd->is_array() && i < sd->size() ? &(*sd)[i] : nullptr,
             unit);
      return;
    }
    if (!value.is_object()) return;
    for (const auto& [key, v] : value.items()) {
      if (key == "format" || key == "type" || key == "fit" || key == "training" || key.starts_with("standard_errors"))
        continue;
      const std::string p = path.empty() ? key : path + "." + key;
      const Json* s = nullptr;
      if (fit && fit->contains(sd_key(p))) s = &(*fit)[sd_key(p)];
      if (key.starts_with("coefficients") && value.contains("standard_errors" + key.substr(12)))
        s = &value["standard_errors" + key.substr(12)];
      walk(v, p, s, unit_of(key));
    }
  }
};

void parameters_section(HtmlReport& r, const std::string& name, const Json& model, int index) {
  r.section(fmt::format("parameters-{}", index), fmt::format("Parameters: {} ({})", name, str_of(model, "type", "?")));
  ParameterRows rows;
  rows.table.caption =
      fmt::format("{}: every parameter, with its standard error (1 sigma) where the fit gave one", name);
  rows.table.header = {"parameter", "value", "standard error", "unit"};
  rows.table.id = fmt::format("parameters-{}", index);
  rows.fit = model.contains("fit") && model["fit"].is_object() ? &model["fit"] : nullptr;
  rows.walk(model, "", nullptr, "");
  r.table(rows.table);
  if (rows.fit) {
    HtmlTable stats{fmt::format("{}: the fit", name), {"statistic", "value", "unit"}, {}, fmt::format("fit-{}", index)};
    for (const auto& [key, v] : rows.fit->items()) {
      if (key.find("_sd") != std::string::npos) continue;
      if (v.is_number())
        stats.rows.push_back({text_cell(key), number_cell(v.get<double>()), text_cell(unit_of(key))});
      else if (v.is_string())
        stats.rows.push_back({text_cell(key), text_cell(v.get<std::string>()), text_cell("")});
      else if (v.is_array() && v.size() <= 3 &&
               std::all_of(v.begin(), v.end(), [](const Json& x) { return x.is_number(); }))
        for (std::size_t i = 0; i < v.size(); ++i)
          stats.rows.push_back(
              {text_cell(fmt::format("{}[{}]", key, i)), number_cell(v[i].get<double>()), text_cell(unit_of(key))});
    }
    if (!stats.rows.empty()) r.table(stats);
  }
}

// A production line's verdict: each limit's value, bounds and margin (gyrocal batch).
void verdict_table(HtmlReport& r, const Json& v) {
  const bool pass = bool_of(v, "pass");
  r.paragraph(pass ? "Verdict: PASS, every limit met." : "Verdict: FAIL. " + str_of(v, "reason", ""));
  HtmlTable t{"The limits of the line's spec", {"figure", "value", "min", "max", "margin", "verdict"}, {}, "verdict"};
  const auto bound = [](double b) { return std::isfinite(b) ? number_cell(b) : text_cell("none"); };
  if (v.contains("limits") && v["limits"].is_array())
    for (const Json& l : v["limits"]) {
      const std::string unit = str_of(l, "unit", "");
      t.rows.push_back({text_cell(str_of(l, "figure", "?") + " (" + unit + ")"), number_cell(num_of(l, "value", NAN)),
                        bound(num_of(l, "min", -INFINITY)), bound(num_of(l, "max", INFINITY)),
                        number_cell(num_of(l, "margin", NAN)), text_cell(bool_of(l, "pass") ? "pass" : "FAIL")});
    }
  r.table(t);
}

void summary_section(HtmlReport& r, const ReportInput& in) {
  r.section("summary", "Summary");
  HtmlTable t{"What this calibration is made of", {"item", "value"}, {}, "summary"};
  for (const auto& [name, model] : in.models)
    t.rows.push_back(
        {text_cell("model " + name), text_cell(str_of(model, "type", "?") + ", " + str_of(model, "format", "?"))});
  if (in.log != nullptr && in.log->rows() > 1) {
    const std::vector<double>& time = in.log->t_s();
    const double span = time.back() - time.front();
    t.rows.push_back({text_cell("log"), text_cell(in.log_name)});
    t.rows.push_back({text_cell("samples"), number_cell(static_cast<double>(in.log->rows()))});
    t.rows.push_back({text_cell("duration (s)"), number_cell(span)});
    t.rows.push_back({text_cell("sample rate (Hz)"), number_cell(static_cast<double>(in.log->rows() - 1) / span)});
    if (in.log->has("temp")) {
      const auto [lo, hi] = std::minmax_element(in.log->column("temp").begin(), in.log->column("temp").end());
      t.rows.push_back({text_cell("temperature span (deg C)"), text_cell(fmt::format("{:.2f} to {:.2f}", *lo, *hi))});
    }
  }
  if (in.log == nullptr && in.thermal != nullptr && in.thermal->size() > 1) {
    const ThermalSeries& s = *in.thermal;
    t.rows.push_back({text_cell("log"), text_cell(in.log_name)});
    t.rows.push_back({text_cell("samples"), number_cell(static_cast<double>(s.total_samples))});
    t.rows.push_back({text_cell("duration (s)"), number_cell(s.t_s.back() - s.t_s.front())});
    t.rows.push_back({text_cell("temperature span (deg C)"),
                      text_cell(fmt::format("{:.2f} to {:.2f}", s.min_temp_c, s.max_temp_c))});
  }
  if (in.means != nullptr)
    t.rows.push_back({text_cell("plateaus"), number_cell(static_cast<double>(in.means->rows.size()))});
  r.table(t);
  if (in.verdict != nullptr) verdict_table(r, *in.verdict);
  for (const std::string& w : in.warnings) r.warning(w);
}

void rate_table_section(HtmlReport& r, const ReportInput& in) {
  const PlateauTable& means = *in.means;
  r.section("rate-table", "Rate table: plateau means and residuals");
  HtmlTable t{"Table 1: each plateau's mean output, from " + means.label(),
              {"axis", "rate (deg/s)", "samples", "gx (deg/s)", "gy (deg/s)", "gz (deg/s)", "sd gx (deg/s)",
               "sd gy (deg/s)", "sd gz (deg/s)"},
              {},
              "means"};
  for (const Plateau& p : means.rows) {
    std::vector<HtmlCell> row{text_cell(std::string(1, kAxes[p.axis])), number_cell(p.rate_dps),
                              number_cell(static_cast<double>(p.n))};
    for (int i = 0; i < 3; ++i) row.push_back(number_cell(p.raw_dps[i], 7));
    for (int i = 0; i < 3; ++i) row.push_back(number_cell(p.raw_sd_dps[i], 4));
    t.rows.push_back(std::move(row));
  }
  r.table(t);
  int k = 0;
  for (const auto& [name, json] : in.models) {
    std::unique_ptr<Model> model;
    try {
      model = model_from_json(json, name);
    } catch (const Error&) {
      continue;
    }
    svg::Plot plot(fmt::format("{}: residual per plateau", name),
                   "The compensated rate minus the table's, on the plateau's own axis, with the standard error of "
                   "the plateau's mean as error bars",
                   {"table rate (deg/s)"}, {"residual (deg/s)"});
    for (int axis = 0; axis < 3; ++axis) {
      std::vector<double> x, y, e;
      for (const Plateau& p : means.rows) {
        if (p.axis != axis) continue;
        const Eigen::Vector3d w = model->rate_dps(p.raw_dps);
        x.push_back(p.rate_dps);
        y.push_back(w[axis] - p.true_dps[axis]);
        e.push_back(p.raw_sd_dps[axis] / std::sqrt(static_cast<double>(std::max<std::size_t>(p.n, 1))));
      }
      plot.points(fmt::format("{} axis", kAxes[axis]), x, y, axis, e);
    }
    r.plot(plot, fmt::format("Figure: the residual of {} at each plateau of {}", name, means.label()));
    ++k;
  }
}

// Tables 2 to 4 of the source paper's layout: per axis, each validation rate's raw output and every
// model's compensated output and error (validate --json).
void validation_section(HtmlReport& r, const Json& rows) {
  if (!rows.is_array() || rows.empty()) return;
  struct Entry {
    double raw = NAN;
    std::map<std::string, std::pair<double, double>> models;  // compensated, error
  };
  std::array<std::map<double, Entry>, 3> by_axis;
  std::vector<std::string> models;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_model;
  for (const Json& row : rows) {
    if (!row.is_object() || !row.contains("abs_error_dps") || !row["abs_error_dps"].is_number()) continue;
    const std::string model = str_of(row, "model", "?"), axis = str_of(row, "axis", "x");
    const std::size_t i = axis == "y" ? 1 : axis == "z" ? 2 : 0;
    const double rate = num_of(row, "rate_dps", 0.0), error = row["abs_error_dps"].get<double>();
    const auto at = [&](const char* key) {
      return row.contains(key) && row[key].is_array() && row[key].size() == 3 && row[key][i].is_number()
                 ? row[key][i].get<double>()
                 : NAN;
    };
    Entry& e = by_axis[i][rate];
    e.raw = at("raw_dps");
    e.models[model] = {at("compensated_dps"), error};
    if (std::find(models.begin(), models.end(), model) == models.end()) models.push_back(model);
    by_model[model].first.push_back(rate);
    by_model[model].second.push_back(error);
  }
  if (models.empty()) return;
  r.section("validation", "Validation: error per rate and model");
  svg::Plot plot("Validation error per rate",
                 "The compensated rate's absolute error at each validation rate, per model", {"rate (deg/s)"},
                 {"absolute error (deg/s)"});
  int k = 0;
  for (const auto& [model, xy] : by_model) plot.points(model, xy.first, xy.second, k++);
  r.plot(plot, "Figure: the validation error of every model at every rate");
  for (std::size_t i = 0; i < 3; ++i) {
    if (by_axis[i].empty()) continue;
    HtmlTable t{fmt::format("Table {}: validation about {}, the raw output and each model's compensated output and "
                            "absolute error",
                            2 + i, kAxes[i]),
                {"rate (deg/s)", "raw (deg/s)"},
                {},
                fmt::format("validation-{}", kAxes[i])};
    for (const std::string& m : models) {
      t.header.push_back(m + " (deg/s)");
      t.header.push_back(m + " error (deg/s)");
    }
    for (const auto& [rate, e] : by_axis[i]) {
      std::vector<HtmlCell> row{number_cell(rate), number_cell(e.raw)};
      for (const std::string& m : models) {
        const auto it = e.models.find(m);
        row.push_back(it == e.models.end() ? text_cell("") : number_cell(it->second.first));
        row.push_back(it == e.models.end() ? text_cell("") : number_cell(it->second.second));
      }
      t.rows.push_back(std::move(row));
    }
    r.table(t);
  }
}

void compare_section(HtmlReport& r, const Json& rows) {
  if (!rows.is_array() || rows.empty()) return;
  r.section("comparison", "Comparison of the models (cross-validation)");
  const auto num = [](const Json& row, const char* key) {
    return row.contains(key) && row[key].is_number() ? number_cell(row[key].get<double>(), 4) : text_cell("");
  };
  const auto ci = [](const Json& row, const char* key) {
    return row.contains(key) && row[key].is_array() && row[key].size() == 2 && row[key][0].is_number() &&
                   row[key][1].is_number()
               ? text_cell(fmt::format("[{:.4g}, {:.4g}]", row[key][0].get<double>(), row[key][1].get<double>()))
               : text_cell("");
  };
  HtmlTable t{
      "Leave-one-rate-out cross-validation, each model ranked in each band by its mean absolute error on the "
      "held-out rates, with the percentile-bootstrap interval (compare --json)",
      {"model", "parameters", "low band rank", "low band (deg/s)", "interval (deg/s)", "high band rank",
       "high band (deg/s)", "interval (deg/s)", "validation low (deg/s)", "validation high (deg/s)"},
      {},
      "comparison"};
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> per_rate;
  for (const Json& row : rows) {
    if (!row.is_object()) continue;
    if (bool_of(row, "summary")) {
      t.rows.push_back({text_cell(str_of(row, "model", "?")), num(row, "parameters"), num(row, "low_band_rank"),
                        num(row, "low_band_dps"), ci(row, "low_band_ci_dps"), num(row, "high_band_rank"),
                        num(row, "high_band_dps"), ci(row, "high_band_ci_dps"), num(row, "validation_low_band_dps"),
                        num(row, "validation_high_band_dps")});
    } else if (row.contains("abs_error_dps") && row["abs_error_dps"].is_number()) {
      auto& xy = per_rate[str_of(row, "model", "?")];
      xy.first.push_back(std::abs(num_of(row, "rate_dps", 0.0)));
      xy.second.push_back(row["abs_error_dps"].get<double>());
    }
  }
  if (!t.rows.empty()) r.table(t);
  if (per_rate.empty()) return;
  svg::Plot plot("Held-out error per rate", "Each model's absolute error on every held-out plateau, against |rate|",
                 {"held-out |rate| (deg/s)", svg::Scale::log10}, {"absolute error (deg/s)", svg::Scale::log10});
  int k = 0;
  for (const auto& [model, xy] : per_rate) plot.points(model, xy.first, xy.second, k++);
  r.plot(plot, "Figure: the cross-validation error of every model at every held-out rate");
}

void metrics_section(HtmlReport& r, const Json& metrics) {
  if (!metrics.is_object()) return;
  std::vector<std::string> axes, keys;
  std::set<std::string> seen;
  for (const auto& [axis, m] : metrics.items()) {
    if (!m.is_object()) continue;
    axes.push_back(axis);
    for (const auto& [key, v] : m.items())
      if ((v.is_number() || v.is_null()) && seen.insert(key).second) keys.push_back(key);
  }
  if (axes.empty()) return;
  r.section("metrics", "Figures of merit");
  HtmlTable t{
      "Per axis, from the plateau means (metrics --json; IEEE Std 952 and 1431 rate-test data reduction); "
      "blank: not determined",
      {"figure"},
      {},
      "metrics"};
  t.header.insert(t.header.end(), axes.begin(), axes.end());
  for (const std::string& key : keys) {
    std::vector<HtmlCell> row{text_cell(key)};
    for (const std::string& axis : axes) {
      const Json& m = metrics[axis];
      row.push_back(m.contains(key) && m[key].is_number() ? number_cell(m[key].get<double>()) : text_cell(""));
    }
    t.rows.push_back(std::move(row));
  }
  r.table(t);
  if (metrics.contains("notes") && metrics["notes"].is_array())
    for (const Json& n : metrics["notes"])
      if (n.is_string()) r.paragraph(n.get<std::string>());
}

// A network's training (its performance per epoch, as nntool plots it) and, with the means, its
// regression: the compensated rate against the table's on every plateau, with R per axis.
void network_section(
    HtmlReport& r, const std::string& name, const Json& json, const Model& model, const PlateauTable* means) {
  if (str_of(json, "type", "") != "nn") return;
  r.section("network-" + name, "Network: " + name);
  if (json.contains("training") && json["training"].contains("epochs") && json["training"]["epochs"].is_array()) {
    std::vector<double> epoch, train, val, test;
    for (const Json& e : json["training"]["epochs"]) {
      if (!e.is_object()) continue;
      epoch.push_back(num_of(e, "epoch", 0.0) + 1);
      train.push_back(num_of(e, "train_mse", NAN));
      val.push_back(num_of(e, "val_mse", NAN));
      test.push_back(num_of(e, "test_mse", NAN));
    }
    svg::Plot p(name + ": performance", "The mean squared error on the training, validation and test sets per epoch",
                {"epoch"}, {"mean squared error (scaled)", svg::Scale::log10});
    p.line("train", epoch, train, 0);
    p.line("validation", epoch, val, 1);
    p.line("test", epoch, test, 2);
    r.plot(p, fmt::format("Figure: the training of {}; the best validation epoch is {}", name,
                          num_of(json["training"], "best_epoch", -1)));
  }
  if (means == nullptr || means->rows.empty()) return;
  svg::Plot p(name + ": regression", "The compensated rate against the table's rate on every plateau, per axis",
              {"table rate (deg/s)"}, {"compensated rate (deg/s)"});
  HtmlTable t{name + ": the regression's R per axis", {"axis", "R", "plateaus"}, {}, "regression-" + name};
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> x, y;
    for (const Plateau& pl : means->rows)
      if (pl.axis == axis) {
        x.push_back(pl.true_dps[axis]);
        y.push_back(model.rate_dps(pl.raw_dps)[axis]);
      }
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < x.size(); ++i) mx += x[i], my += y[i];
    mx /= static_cast<double>(std::max<std::size_t>(x.size(), 1));
    my /= static_cast<double>(std::max<std::size_t>(y.size(), 1));
    double sxy = 0, sxx = 0, syy = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
      sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx), syy += (y[i] - my) * (y[i] - my);
    p.points(fmt::format("{} axis", kAxes[axis]), x, y, axis);
    t.rows.push_back({text_cell(std::string(1, kAxes[axis])), number_cell(sxy / std::sqrt(sxx * syy), 8),
                      number_cell(static_cast<double>(x.size()))});
  }
  r.plot(p, "Figure: the network's regression on the plateau means (a perfect fit lies on the diagonal)");
  r.table(t);
}

void handheld_section(HtmlReport& r, const ReportInput& in, const Model* model) {
  const RateLog& log = *in.log;
  if (!log.has("ax") || log.rows() < 10) return;
  StaticDetection d;
  try {
    d = detect_static(log);
  } catch (const Error&) {
    return;
  }
  r.section("handheld", "Hand-held session");
  svg::Plot plot("The session", "The gyro's three axes over the session, the rests the static detector found shaded",
                 {"time (s)"}, {"rate (deg/s)"});
  for (int i = 0; i < 3; ++i) plot.line(fmt::format("g{}", kAxes[i]), log.t_s(), log.raw_dps(i), i);
  for (const StaticInterval& s : d.intervals) plot.span(s.start_s, s.end_s, "rest found");
  r.plot(plot, fmt::format("Figure: {} with its {} rests", in.log_name, d.intervals.size()));
  const AccelCorrection* accel = model ? model->accel_correction() : nullptr;
  HtmlTable t{"Each rest: its time and gravity's magnitude, raw and calibrated",
              {"rest", "start (s)", "end (s)", "samples", "|a| raw (m/s^2)", "|f| calibrated (m/s^2)"},
              {},
              "rests"};
  std::vector<double> idx, raw, cal;
  for (std::size_t k = 0; k < d.intervals.size(); ++k) {
    const StaticInterval& s = d.intervals[k];
    const double a = s.accel_mean_mps2.norm();
    const double f = accel ? accel->specific_force_mps2(s.accel_mean_mps2).norm() : NAN;
    t.rows.push_back({number_cell(static_cast<double>(k + 1)), number_cell(s.start_s), number_cell(s.end_s),
                      number_cell(static_cast<double>(s.samples())), number_cell(a), number_cell(f)});
    idx.push_back(static_cast<double>(k + 1));
    raw.push_back(a);
    cal.push_back(f);
  }
  svg::Plot g("Gravity at each rest", "The magnitude of the accelerometer's mean at each rest, raw and calibrated",
              {"rest"}, {"|a| (m/s^2)"});
  g.points("raw", idx, raw, 1);
  if (accel) g.points("calibrated", idx, cal, 0);
  r.plot(g, "Figure: a calibrated accelerometer reads one gravity at every rest");
  r.table(t);
}

// sigma(tau) of the IEEE Std 952 terms (its Table C.1 / Annex C slopes).
void allan_section(HtmlReport& r, const Json& allan) {
  if (!allan.is_object() || allan.empty()) return;
  r.section("allan", "Allan deviation");
  std::vector<std::string> keys;
  std::set<std::string> seen;
  int k = 0;
  for (const auto& item : allan.items()) {
    const std::string& axis = item.key();
    const Json& a = item.value();  // a name, not a binding: the lambdas below take it
    if (!a.is_object() || !a.contains("tau_s") || !a.contains("adev")) continue;
    const std::string unit = str_of(a, "unit", "");
    svg::Plot plot(fmt::format("{}: Allan deviation", axis),
                   "The overlapping Allan deviation with its interval, and the noise terms fitted to it",
                   {"tau (s)", svg::Scale::log10}, {fmt::format("Allan deviation ({})", unit), svg::Scale::log10});
    const auto vec = [&](const char* key) {
      std::vector<double> v;
      if (a.contains(key) && a[key].is_array())
        for (const Json& x : a[key]) v.push_back(x.is_number() ? x.get<double>() : NAN);
      return v;
    };
    const std::vector<double> tau = vec("tau_s");
    if (a.contains("adev_low") && a.contains("adev_high"))
      plot.band("interval", tau, vec("adev_low"), vec("adev_high"), 0);
    plot.line("Allan deviation", tau, vec("adev"), 0);
    if (a.contains("fit") && a["fit"].is_object()) {
      const Json& f = a["fit"];
      const auto term = [&](std::initializer_list<const char*> names, double scale) {
        for (const char* n : names)
          if (f.contains(n) && f[n].is_number() && f[n].get<double>() > 0) return f[n].get<double>() * scale;
        return 0.0;
      };
      const double N = term({"noise_density_dps_rthz", "noise_density_mps2_rthz"}, 1);
      const double B =
          term({"bias_instability_dps", "bias_instability_mps2"}, 1) + term({"bias_instability_dph"}, 1.0 / 3600);
      const double K = term({"rate_random_walk_dps_rts", "random_walk_mps3_rthz"}, 1);
      std::vector<double> n_line, b_line, k_line;
      for (double t : tau) {
        n_line.push_back(N > 0 ? N / std::sqrt(t) : NAN);
        b_line.push_back(B > 0 ? B * std::sqrt(2 * std::log(2.0) / kPi) : NAN);
        k_line.push_back(K > 0 ? K * std::sqrt(t / 3) : NAN);
      }
      if (N > 0) plot.line("white noise N / sqrt(tau)", tau, n_line, 1);
      if (B > 0) plot.line("bias instability 0.664 B", tau, b_line, 2);
      if (K > 0) plot.line("random walk K sqrt(tau / 3)", tau, k_line, 3);
    }
    r.plot(plot, fmt::format("Figure: {} ({}), the terms as IEEE Std 952 Annex C draws them", axis, unit));
    for (const auto& [key, v] : a.items())
      if ((v.is_number() || v.is_null()) && key != "rate_hz" && key != "samples" && seen.insert(key).second)
        keys.push_back(key);
    ++k;
  }
  HtmlTable t{"The noise terms per axis (IEEE Std 952); blank: not shown by the curve", {"term"}, {}, "noise"};
  for (const auto& [axis, a] : allan.items())
    if (a.is_object()) t.header.push_back(axis);
  for (const std::string& key : keys) {
    std::vector<HtmlCell> row{text_cell(key + (unit_of(key).empty() ? "" : " (" + unit_of(key) + ")"))};
    for (const auto& [axis, a] : allan.items())
      if (a.is_object())
        row.push_back(a.contains(key) && a[key].is_number() ? number_cell(a[key].get<double>()) : text_cell(""));
    t.rows.push_back(std::move(row));
  }
  r.table(t);
}

void thermal_section(
    HtmlReport& r, const ReportInput& in, const std::string& name, const Json& json, const Model& model) {
  const ThermalCorrection* tc = model.thermal_correction();
  if (!tc) return;
  r.section("thermal", "Thermal: bias against temperature");
  // the session's one-second means (the thermal fit's own reduction of the log)
  ThermalSeries own;
  const ThermalSeries* series = in.thermal;
  if (series == nullptr && in.log != nullptr && in.log->has("temp") && in.log->rows() > 1) {
    try {
      own = thermal_series(*in.log);
      series = &own;
    } catch (const Error&) {
      // a log that turns has no means to show: the curve alone
    }
  }
  static const ThermalSeries kNone;
  const std::vector<double>& mt = (series ? *series : kNone).temp_c;
  const std::array<std::vector<double>, 3>& mg = (series ? *series : kNone).raw_dps;
  svg::Plot plot(name + ": bias against temperature",
                 "The thermal model's bias p(T) per axis over its fitted span, a band of the fit's residual RMS about "
                 "it, and the log's one-second means",
                 {"temperature (deg C)"}, {"bias (deg/s)"});
  for (int i = 0; i < 3; ++i)
    if (!mt.empty())
      plot.points(fmt::format("one-second means g{}", kAxes[i]), mt, mg[static_cast<std::size_t>(i)], 4 + i);
  std::vector<double> temps;
  for (int k = 0; k <= 100; ++k) temps.push_back(tc->tmin_c + (tc->tmax_c - tc->tmin_c) * k / 100.0);
  const Json fit = json.contains("fit") ? json["fit"] : Json();
  for (int i = 0; i < 3; ++i) {
    std::vector<double> b, lo, hi;
    double rms = 0;
    if (fit.is_object() && fit.contains("residual_drift_rms_dps") && fit["residual_drift_rms_dps"].is_array() &&
        fit["residual_drift_rms_dps"].size() == 3 && fit["residual_drift_rms_dps"][i].is_number())
      rms = fit["residual_drift_rms_dps"][i].get<double>();
    for (double t : temps) {
      b.push_back(tc->bias_dps(t)[i]);
      lo.push_back(b.back() - rms);
      hi.push_back(b.back() + rms);
    }
    if (rms > 0) plot.band(fmt::format("p(T) {} +- residual RMS", kAxes[i]), temps, lo, hi, i);
    plot.line(fmt::format("p(T) {}", kAxes[i]), temps, b, i);
  }
  r.plot(plot, "Figure: the bias the thermal model removes at each temperature");
  if (mt.empty()) return;
  // raw against compensated: each axis' one-second means less their first, before and after p(T)
  svg::Plot after(name + ": raw against compensated",
                  "Each axis' one-second means less the first, raw (points) and with p(T) at the logged temperature "
                  "removed (lines)",
                  {"temperature (deg C)"}, {"change of the bias (deg/s)"});
  for (int i = 0; i < 3; ++i) {
    const std::vector<double>& g = mg[static_cast<std::size_t>(i)];
    std::vector<double> raw, comp;
    for (std::size_t k = 0; k < g.size(); ++k) {
      raw.push_back(g[k] - g.front());
      comp.push_back(g[k] - tc->offset_dps(mt[k])[i] - (g.front() - tc->offset_dps(mt.front())[i]));
    }
    after.points(fmt::format("raw g{}", kAxes[i]), mt, raw, 4 + i);
    after.line(fmt::format("compensated g{}", kAxes[i]), mt, comp, i);
  }
  r.plot(after, fmt::format("Figure: the drift left after the thermal model{}",
                            tc->lag_s > 0 ? " (p(T) at the logged temperature: the "
                                            "model's lag is left out here)"
                                          : ""));
}

void provenance_section(HtmlReport& r, const ReportInput& in) {
  r.section("provenance", "Provenance");
  HtmlTable t{"Where this page came from", {"item", "value"}, {}, "provenance"};
  t.rows.push_back({text_cell("gyrocal version"), text_cell(kVersion)});
  for (const auto& [name, model] : in.models)
    t.rows.push_back({text_cell("model format of " + name), text_cell(str_of(model, "format", "?"))});
  for (const auto& [path, hash] : in.input_files) t.rows.push_back({text_cell("SHA-256 of " + path), text_cell(hash)});
  r.table(t);
  if (!in.command_line.empty()) r.code(in.command_line);
}

}  // namespace

std::string file_sha256(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot be read for its SHA-256");
  Sha256 h;
  std::string buf(1 << 16, '\0');
  while (f.read(buf.data(), static_cast<std::streamsize>(buf.size())) || f.gcount() > 0)
    h.update(std::string_view(buf.data(), static_cast<std::size_t>(f.gcount())));
  return h.hex_digest();
}

std::string calibration_report(const ReportInput& in, const std::string& generated) {
  HtmlReport r(in.title);
  summary_section(r, in);
  std::vector<std::unique_ptr<Model>> models;
  for (std::size_t k = 0; k < in.models.size(); ++k) {
    parameters_section(r, in.models[k].first, in.models[k].second, static_cast<int>(k));
    try {
      models.push_back(model_from_json(in.models[k].second, in.models[k].first));
    } catch (const Error&) {
      models.push_back(nullptr);
    }
  }
  if (in.means != nullptr && !in.means->rows.empty()) rate_table_section(r, in);
  if (in.validation != nullptr) validation_section(r, *in.validation);
  if (in.compare != nullptr) compare_section(r, *in.compare);
  if (in.metrics != nullptr) metrics_section(r, *in.metrics);
  for (std::size_t k = 0; k < models.size(); ++k)
    if (models[k]) network_section(r, in.models[k].first, in.models[k].second, *models[k], in.means);
  const Model* handheld = nullptr;
  for (std::size_t k = 0; k < models.size(); ++k)
    if (models[k] && models[k]->accel_correction()) handheld = models[k].get();
  if (in.log != nullptr && (handheld != nullptr || (in.means == nullptr && in.log->has("ax"))))
    handheld_section(r, in, handheld);
  for (std::size_t k = 0; k < models.size(); ++k)
    if (models[k]) thermal_section(r, in, in.models[k].first, in.models[k].second, *models[k]);
  if (in.allan != nullptr) allan_section(r, *in.allan);
  if (!in.texts.empty()) {
    r.section("fit-output", "Fit output");
    for (const auto& [title, text] : in.texts) {
      r.paragraph(title);
      r.code(text);
    }
  }
  provenance_section(r, in);
  return r.render(generated);
}

}  // namespace gyrocal
