#include "gyrocal/evaluate/log_stats.hpp"

#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/log/timing.hpp"

namespace gyrocal {

namespace {

// The channels a log has, in this order, with their units.
std::vector<ChannelStats> channels_of(const std::vector<std::string>& names) {
  std::vector<ChannelStats> c;
  for (const auto& [name, unit] : {std::pair{"gx", "deg/s"},
                                   {"gy", "deg/s"},
                                   {"gz", "deg/s"},
                                   {"ax", "m/s^2"},
                                   {"ay", "m/s^2"},
                                   {"az", "m/s^2"},
                                   {"temp", "deg C"}})
    if (std::find(names.begin(), names.end(), name) != names.end()) c.push_back({name, unit, {}});
  return c;
}

void add_rows(std::vector<ChannelStats>& channels, const RateLog& log, std::size_t first, std::size_t last) {
  for (ChannelStats& c : channels) {
    const std::vector<double>& v = log.column(c.name);
    for (std::size_t r = first; r < last; ++r) c.add(v[r]);
  }
}

// The unit as JSON keys carry it: dps, mps2, degc.
std::string key_unit(const std::string& unit) { return unit == "deg/s" ? "dps" : unit == "m/s^2" ? "mps2" : "degc"; }

Json channels_json(const std::vector<ChannelStats>& channels) {
  Json j = Json::object();
  for (const ChannelStats& c : channels) {
    const std::string u = key_unit(c.unit);
    j[c.name] = {{"mean_" + u, c.s.mean},
                 {"sd_" + u, c.s.sd()},
                 {"min_" + u, c.min},
                 {"max_" + u, c.max},
                 {"standard_error_" + u, c.standard_error()},
                 {"samples", c.s.n}};
  }
  return j;
}

std::string channel_rows(const std::vector<ChannelStats>& channels, const std::string& indent) {
  std::string s;
  for (const ChannelStats& c : channels)
    s += fmt::format("{}{:<5} {:>14.6f} {:>12.6f} {:>14.6f} {:>14.6f} {:>12.2e}  {}\n", indent, c.name, c.s.mean,
                     c.s.sd(), c.min, c.max, c.standard_error(), c.unit);
  return s;
}

}  // namespace

LogStats log_stats(const std::string& path, const LogReadOptions& read) {
  LogReader reader(path, read);
  LogStats out;
  out.source = path;
  out.channels = channels_of(reader.names());
  SampleClock clock;
  RateLog block;
  while (reader.next(block)) {
    if (out.rows == 0) out.first_s = block.t_s().front();
    clock.add(block.t_s());
    add_rows(out.channels, block, 0, block.rows());
    out.rows += block.rows();
    out.last_s = block.t_s().back();
  }
  if (out.rows == 0) throw_at(path, 0, "no data rows after the header");
  out.timing = clock.describe();
  return out;
}

LogStats log_stats(const RateLog& log) {
  if (log.rows() == 0) throw_at(log.source, 0, "no data rows after the header");
  LogStats out;
  out.source = log.source;
  out.channels = channels_of(log.names);
  SampleClock clock;
  clock.add(log.t_s());
  add_rows(out.channels, log, 0, log.rows());
  out.rows = log.rows();
  out.first_s = log.t_s().front();
  out.last_s = log.t_s().back();
  out.timing = clock.describe();
  return out;
}

std::vector<RestStats> rest_stats(const RateLog& log, const StaticOptions& options) {
  const StaticDetection d = detect_static(log, options);
  std::vector<RestStats> rests;
  for (const StaticInterval& i : d.intervals) {
    RestStats r{i, channels_of(log.names)};
    add_rows(r.channels, log, i.first, i.last + 1);
    rests.push_back(std::move(r));
  }
  return rests;
}

std::string log_stats_table(const LogStats& st) {
  std::string s = fmt::format("{}: {} samples over {:.3f} s\n  clock: {}\n\n", st.source, st.rows,
                              st.last_s - st.first_s, st.timing);
  s += fmt::format("{:<5} {:>14} {:>12} {:>14} {:>14} {:>12}\n", "", "mean", "SD", "min", "max", "std. error");
  s += channel_rows(st.channels, "");
  s += "(the standard error of a mean is the white noise's, SD / sqrt(n); gyrocal allan gives the bias instability)\n";
  return s;
}

std::string rest_stats_table(const std::vector<RestStats>& rests) {
  std::string s = fmt::format("{} rests found\n", rests.size());
  for (std::size_t k = 0; k < rests.size(); ++k) {
    const StaticInterval& i = rests[k].interval;
    s += fmt::format("\nrest {}: {:.2f} to {:.2f} s, {} samples\n", k + 1, i.start_s, i.end_s, i.samples());
    s += fmt::format("  {:<5} {:>14} {:>12} {:>14} {:>14} {:>12}\n", "", "mean", "SD", "min", "max", "std. error");
    s += channel_rows(rests[k].channels, "  ");
  }
  return s;
}

Json log_stats_json(const LogStats& st, const std::vector<RestStats>* rests) {
  Json j = {{"format", format_tag("stats", 1)},     {"source", st.source}, {"rows", st.rows},
            {"duration_s", st.last_s - st.first_s}, {"timing", st.timing}, {"channels", channels_json(st.channels)}};
  if (rests) {
    Json list = Json::array();
    for (const RestStats& r : *rests)
      list.push_back({{"start_s", r.interval.start_s},
                      {"end_s", r.interval.end_s},
                      {"samples", r.interval.samples()},
                      {"channels", channels_json(r.channels)}});
    j["rests"] = list;
  }
  return j;
}

}  // namespace gyrocal
