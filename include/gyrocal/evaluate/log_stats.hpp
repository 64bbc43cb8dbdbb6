// The descriptive statistics of a log a bench user asks first: each axis' mean, standard deviation,
// extremes and the temperature, over the whole of a static log (streamed, in constant memory) or
// over each rest a hand-held session's detector finds.
//
// The mean of a gyro axis at rest is its bias. Its standard error here is the white noise's alone,
// SD / sqrt(n): a bias that wanders (the bias instability) makes the true uncertainty larger, and
// `gyrocal allan` says by how much.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/core/json_fwd.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/segment/static_detect.hpp"

namespace gyrocal {

struct ChannelStats {
  std::string name;  // gx, ..., ax, ..., temp
  std::string unit;  // deg/s, m/s^2, deg C
  RunningStats s;
  double min = INFINITY, max = -INFINITY;
  void add(double v) {
    s.add(v);
    min = std::min(min, v);
    max = std::max(max, v);
  }
  double standard_error() const { return s.n ? s.sd() / std::sqrt(static_cast<double>(s.n)) : 0; }
};

struct LogStats {
  std::string source;
  std::size_t rows = 0;
  double first_s = 0, last_s = 0;
  std::string timing;  // the sample clock: nominal rate, gaps, jitter (log/timing.hpp)
  std::vector<ChannelStats> channels;
};
// The whole log, read once in blocks (read: counts, a binary log's stream, --start-s, --end-s).
LogStats log_stats(const std::string& path, const LogReadOptions& read = {});
// The same of a log in memory.
LogStats log_stats(const RateLog& log);

struct RestStats {
  StaticInterval interval;
  std::vector<ChannelStats> channels;
};
// Each rest the static detector finds in a log read whole.
std::vector<RestStats> rest_stats(const RateLog& log, const StaticOptions& options = {});

// For a person, and as JSON: {"source", "rows", "duration_s", "timing", "channels": {"gx":
// {"mean_dps", "sd_dps", "min_dps", "max_dps", "standard_error_dps", "samples"}, ...}} and, for rests,
// {"rests": [{"start_s", "end_s", "samples", "channels": {...}}, ...]}.
std::string log_stats_table(const LogStats& stats);
std::string rest_stats_table(const std::vector<RestStats>& rests);
Json log_stats_json(const LogStats& stats, const std::vector<RestStats>* rests = nullptr);

}  // namespace gyrocal
