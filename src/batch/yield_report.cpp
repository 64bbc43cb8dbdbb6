// The yield report (batch/yield_report.hpp).
#include "gyrocal/batch/yield_report.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fmt/format.h>
#include <map>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/report/html.hpp"
#include "gyrocal/report/svg.hpp"

namespace gyrocal {

namespace {

double number(const SqlValue& v) { return v ? std::strtod(v->c_str(), nullptr) : NAN; }

// Seconds since the epoch of an ISO 8601 UTC time as utc_now writes it.
double epoch_s(const std::string& iso) {
  std::tm tm{};
  int ms = 0;
  if (std::sscanf(iso.c_str(), "%d-%d-%dT%d:%d:%d.%dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour, &tm.tm_min,
                  &tm.tm_sec, &ms) < 6)
    return NAN;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return static_cast<double>(timegm(&tm)) + ms / 1000.0;
}

struct Run {
  std::string id, serial, finished, reason, log;
  bool pass = false;
  double t = NAN;
};
struct Value {
  std::size_t run = 0;  // index into runs
  double value = NAN, se = NAN, margin = NAN, sigma = NAN, min = -INFINITY, max = INFINITY;
  bool pass = false;
};
struct Limit {
  std::string figure, unit;
  double min = -INFINITY, max = INFINITY;
  std::vector<Value> values;  // in run order
};

std::string chosen_spec(SqlConnection& db, const YieldReportOptions& o) {
  if (!o.spec_sha256.empty()) return o.spec_sha256;
  const auto rows = db.query("SELECT spec_sha256 FROM runs ORDER BY run_id DESC LIMIT 1");
  if (rows.empty() || !rows[0][0]) throw Error("the results database holds no run yet");
  return *rows[0][0];
}

void totals_section(HtmlReport& r,
                    const std::vector<Run>& runs,
                    const std::map<std::string, std::size_t>& newest,
                    YieldReport& y) {
  r.section("yield", "Yield");
  y.runs = runs.size();
  y.units = newest.size();
  for (const Run& run : runs) y.passed_runs += run.pass ? 1 : 0;
  for (const auto& [serial, k] : newest) (runs[k].pass ? y.passing_units : y.failing_units)++;
  HtmlTable t{"The line's totals", {"item", "value"}, {}, "totals"};
  t.rows.push_back({text_cell("units"), number_cell(static_cast<double>(y.units))});
  t.rows.push_back({text_cell("runs"), number_cell(static_cast<double>(y.runs))});
  t.rows.push_back(
      {text_cell("first-pass yield (% of runs)"),
       number_cell(y.runs ? 100.0 * static_cast<double>(y.passed_runs) / static_cast<double>(y.runs) : NAN, 4)});
  t.rows.push_back(
      {text_cell("final yield (% of units, newest run)"),
       number_cell(y.units ? 100.0 * static_cast<double>(y.passing_units) / static_cast<double>(y.units) : NAN, 4)});
  t.rows.push_back({text_cell("failing units"), number_cell(static_cast<double>(y.failing_units))});
  r.table(t);
  // yield by hour of the runs' end
  double t0 = INFINITY;
  for (const Run& run : runs) t0 = std::min(t0, run.t);
  std::map<long, std::pair<double, double>> bins;  // hour -> (passed, runs)
  for (const Run& run : runs)
    if (std::isfinite(run.t)) {
      auto& b = bins[static_cast<long>(std::floor((run.t - t0) / 3600))];
      b.first += run.pass ? 1 : 0;
      b.second += 1;
    }
  std::vector<double> x, yv;
  for (const auto& [hour, b] : bins) {
    x.push_back(static_cast<double>(hour) + 0.5);
    yv.push_back(100 * b.first / b.second);
  }
  svg::Axis ya("first-pass yield (%)");
  ya.min = 0;
  ya.max = 100;
  svg::Plot p("Yield over time", "The share of runs that passed in each hour since the first run",
              {"time since the first run (h)"}, ya);
  p.points("runs that passed, per hour", x, yv, 0);
  if (x.size() > 1) p.line("yield per hour", x, yv, 0);
  r.plot(p, fmt::format("Yield per hour of the runs' end ({} hours; the first run {})", bins.size(),
                        runs.empty() ? "-" : runs.front().finished));
}

// newest: the index of each unit's newest run.
void histogram(HtmlReport& r, const Limit& l, const std::set<std::size_t>& newest) {
  std::vector<double> v;
  for (const Value& x : l.values)
    if (newest.contains(x.run) && std::isfinite(x.value)) v.push_back(x.value);
  if (v.empty()) return;
  double lo = *std::min_element(v.begin(), v.end()), hi = *std::max_element(v.begin(), v.end());
  if (std::isfinite(l.min)) lo = std::min(lo, l.min);
  if (std::isfinite(l.max)) hi = std::max(hi, l.max);
  if (!(hi > lo)) hi = lo + 1;
  const double pad = 0.05 * (hi - lo);  // a bound at the range's end stays in sight
  lo -= pad;
  hi += pad;
  const std::size_t bins =
      std::clamp<std::size_t>(static_cast<std::size_t>(std::sqrt(static_cast<double>(v.size()))) + 1, 5, 60);
  const double w = (hi - lo) / static_cast<double>(bins);
  std::vector<double> count(bins, 0);
  for (double x : v) count[std::min(bins - 1, static_cast<std::size_t>((x - lo) / w))] += 1;
  std::vector<double> sx, sy;  // the histogram's outline, as steps
  for (std::size_t b = 0; b < bins; ++b) {
    const double a = lo + w * static_cast<double>(b);
    sx.insert(sx.end(), {a, a, a + w, a + w});
    sy.insert(sy.end(), {0, count[b], count[b], 0});
  }
  const double top = *std::max_element(count.begin(), count.end());
  svg::Plot p(fmt::format("{}: histogram", l.figure),
              fmt::format("The units' newest {} ({}) in {} bins, with the limit's bounds", l.figure, l.unit, bins),
              {fmt::format("{} ({})", l.figure, l.unit)}, {"units"});
  p.line("units per bin", sx, sy, 0);
  if (std::isfinite(l.min)) p.line(fmt::format("min {:.6g}", l.min), {l.min, l.min}, {0, top}, 5);
  if (std::isfinite(l.max)) p.line(fmt::format("max {:.6g}", l.max), {l.max, l.max}, {0, top}, 5);
  r.plot(p, fmt::format("{}: {} units, bins of {:.4g} {}", l.figure, v.size(), w, l.unit));
}

void control_chart(HtmlReport& r, const Limit& l) {
  std::vector<double> x, v;
  for (std::size_t k = 0; k < l.values.size(); ++k)
    if (std::isfinite(l.values[k].value)) {
      x.push_back(static_cast<double>(k + 1));
      v.push_back(l.values[k].value);
    }
  if (v.size() < 2) return;
  double mean = 0, mr = 0;
  for (double a : v) mean += a;
  mean /= static_cast<double>(v.size());
  for (std::size_t k = 1; k < v.size(); ++k) mr += std::abs(v[k] - v[k - 1]);
  mr /= static_cast<double>(v.size() - 1);
  const double sigma = mr / 1.128, ucl = mean + 3 * sigma, lcl = mean - 3 * sigma;
  std::size_t outside = 0;
  for (double a : v) outside += (a > ucl || a < lcl) ? 1 : 0;
  const double first = x.front(), last = x.back();
  svg::Plot p(
      fmt::format("{}: control chart", l.figure),
      fmt::format("Each run's {} in run order, the mean and the 3-sigma lines of an individuals chart", l.figure),
      {"run (in order)"}, {fmt::format("{} ({})", l.figure, l.unit)});
  p.points("runs", x, v, 0);
  p.line(fmt::format("mean {:.6g}", mean), {first, last}, {mean, mean}, 1);
  p.line(fmt::format("mean + 3 sigma ({:.6g})", ucl), {first, last}, {ucl, ucl}, 2);
  p.line(fmt::format("mean - 3 sigma ({:.6g})", lcl), {first, last}, {lcl, lcl}, 3);
  if (std::isfinite(l.max)) p.line(fmt::format("max {:.6g}", l.max), {first, last}, {l.max, l.max}, 5);
  if (std::isfinite(l.min)) p.line(fmt::format("min {:.6g}", l.min), {first, last}, {l.min, l.min}, 5);
  r.plot(p, fmt::format("{}: {} runs, mean {:.6g} {}, sigma {:.4g} (moving range), {} outside the 3-sigma lines",
                        l.figure, v.size(), mean, l.unit, sigma, outside));
}

}  // namespace

YieldReport yield_report(SqlConnection& db, const YieldReportOptions& o, const std::string& generated) {
  YieldReport y;
  const bool every = o.spec_sha256 == "all";
  const std::string spec = every ? "" : chosen_spec(db, o);
  const std::string where = every ? "" : " WHERE spec_sha256 = $1";
  const std::vector<SqlValue> params = every ? std::vector<SqlValue>{} : std::vector<SqlValue>{spec};
  std::vector<Run> runs;
  std::map<std::string, std::size_t> index_of, newest;
  for (const SqlRow& row :
       db.query("SELECT run_id, serial, finished_utc, verdict, reason, log_path FROM runs" + where + " ORDER BY run_id",
                params)) {
    Run run{row[0].value_or(""),
            row[1].value_or(""),
            row[2].value_or(""),
            row[4].value_or(""),
            row[5].value_or(""),
            row[3] == std::string("pass"),
            NAN};
    run.t = epoch_s(run.finished);
    index_of[run.id] = runs.size();
    if (!run.serial.empty()) newest[run.serial] = runs.size();
    runs.push_back(std::move(run));
  }
  std::string name = "?";
  if (!every) {
    const auto rows = db.query("SELECT name FROM specs WHERE spec_sha256 = $1", {spec});
    if (!rows.empty() && rows[0][0]) name = *rows[0][0];
  }
  std::vector<Limit> limits;
  std::map<std::string, std::size_t> limit_of;
  for (const SqlRow& row :
       db.query("SELECT figure, unit, min_value, max_value FROM limits" + where + " ORDER BY figure", params)) {
    if (limit_of.contains(row[0].value_or(""))) continue;
    limit_of[row[0].value_or("")] = limits.size();
    limits.push_back({row[0].value_or(""),
                      row[1].value_or(""),
                      row[2] ? number(row[2]) : -INFINITY,
                      row[3] ? number(row[3]) : INFINITY,
                      {}});
  }
  const std::string vwhere = every ? "" : " WHERE r.spec_sha256 = $1";
  for (const SqlRow& row :
       db.query("SELECT v.run_id, v.figure, v.value, v.standard_error, v.margin, v.margin_sigma, "
                "v.pass, v.min_value, v.max_value FROM verdicts v JOIN runs r ON r.run_id = v.run_id" +
                    vwhere + " ORDER BY v.run_id",
                params)) {
    const auto run = index_of.find(row[0].value_or(""));
    const auto lim = limit_of.find(row[1].value_or(""));
    if (run == index_of.end() || lim == limit_of.end()) continue;
    limits[lim->second].values.push_back({run->second, number(row[2]), number(row[3]), number(row[4]), number(row[5]),
                                          row[7] ? number(row[7]) : -INFINITY, row[8] ? number(row[8]) : INFINITY,
                                          row[6] == std::string("1")});
  }
  HtmlReport r(fmt::format("gyrocal yield report: line {}", name));
  r.paragraph(every ? "Every spec's runs." : fmt::format("The runs of spec {} (SHA-256 {}).", name, spec));
  totals_section(r, runs, newest, y);
  std::set<std::size_t> newest_runs;
  for (const auto& [serial, k] : newest) newest_runs.insert(k);
  for (const Limit& l : limits) {
    r.section("limit-" + l.figure, fmt::format("{} ({})", l.figure, l.unit));
    histogram(r, l, newest_runs);
    control_chart(r, l);
  }
  r.section("failing", "Failing units");
  HtmlTable fail{"Each failing unit's newest run and its reason", {"serial", "run", "log", "reason"}, {}, "failing"};
  for (const auto& [serial, k] : newest)
    if (!runs[k].pass && fail.rows.size() < o.max_listed)
      fail.rows.push_back(
          {text_cell(serial), text_cell(runs[k].id), text_cell(runs[k].log), text_cell(runs[k].reason)});
  for (const Run& run : runs)  // a log without a serial
    if (run.serial.empty() && !run.pass && fail.rows.size() < o.max_listed)
      fail.rows.push_back({text_cell("(none)"), text_cell(run.id), text_cell(run.log), text_cell(run.reason)});
  if (fail.rows.empty())
    r.paragraph("No unit fails.");
  else
    r.table(fail);
  r.section("near", "Units near a limit");
  r.paragraph(
      fmt::format("Passing units within {:g} standard errors of a bound (or within {:g} % of the bound where the "
                  "figure has no standard error).",
                  o.near_sigma, 100 * o.near_fraction));
  HtmlTable near{
      "Passing units near a limit", {"serial", "figure", "value", "bound", "margin", "margin (sigma)"}, {}, "near"};
  std::map<std::string, bool> near_units;
  for (const Limit& l : limits)
    for (const Value& v : l.values) {
      if (!newest_runs.contains(v.run) || !runs[v.run].pass) continue;
      const double bound = v.value - v.min < v.max - v.value ? v.min : v.max;
      const bool close = std::isfinite(v.sigma) ? v.sigma < o.near_sigma : v.margin < o.near_fraction * std::abs(bound);
      if (!close) continue;
      near_units[runs[v.run].serial] = true;
      if (near.rows.size() < o.max_listed)
        near.rows.push_back({text_cell(runs[v.run].serial), text_cell(l.figure + " (" + l.unit + ")"),
                             number_cell(v.value), number_cell(bound), number_cell(v.margin), number_cell(v.sigma, 3)});
    }
  y.near_units = near_units.size();
  if (near.rows.empty())
    r.paragraph("No passing unit is near a limit.");
  else
    r.table(near);
  y.html = r.render(generated);
  return y;
}

}  // namespace gyrocal
