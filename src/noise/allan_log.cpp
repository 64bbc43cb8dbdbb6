// A static log file to Allan deviations: read once, each column integrated as it streams by.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/noise/allan.hpp"

namespace gyrocal {

void AllanLogOptions::validate() const {
  allan_clusters(1000, taus);  // a bad spacing throws a usage Error
  allan.validate();
  if (rate_hz != 0 && !(rate_hz > 0 && std::isfinite(rate_hz)))
    throw_usage("--rate-hz: the sample rate must be a finite number > 0 Hz");
}

namespace {

// Signs that a log is not static, gathered as it streams by: the true-rate columns, when the log
// has them, and the range of the one-second means of each gyro axis.
struct StaticCheck {
  std::size_t per_mean = 1;
  double sum[3] = {0, 0, 0};
  std::size_t count = 0;
  double low[3] = {INFINITY, INFINITY, INFINITY}, high[3] = {-INFINITY, -INFINITY, -INFINITY};
  double true_rate_dps = 0;  // largest |wx|, |wy|, |wz|

  void add(const RateLog& block) {
    for (const char* w : {"wx", "wy", "wz"})
      if (block.has(w))
        for (double v : block.column(w)) true_rate_dps = std::max(true_rate_dps, std::abs(v));
    const std::vector<double>* g[3] = {&block.column("gx"), &block.column("gy"), &block.column("gz")};
    for (std::size_t r = 0; r < block.rows(); ++r) {
      for (int i = 0; i < 3; ++i) sum[i] += (*g[i])[r];
      if (++count < per_mean) continue;
      for (int i = 0; i < 3; ++i) {
        const double mean = sum[i] / static_cast<double>(count);
        low[i] = std::min(low[i], mean);
        high[i] = std::max(high[i], mean);
        sum[i] = 0;
      }
      count = 0;
    }
  }

  void warn(const std::string& path, std::vector<std::string>& warnings) const {
    if (true_rate_dps > kStaticTrueRateLimitDps)
      warnings.push_back(
          fmt::format("{}: the true-rate columns (wx, wy, wz) reach {:.4g} deg/s: the table turns, so "
                      "this is not a static log and the noise terms describe the turning too",
                      path, true_rate_dps));
    for (int i = 0; i < 3; ++i)
      if (high[i] - low[i] > kStaticRangeLimitDps)
        warnings.push_back(
            fmt::format("{}: the one-second means of g{} span {:.4g} deg/s (at most {:g} deg/s is "
                        "expected of a gyro at rest): is this log static?",
                        path, axis_letter(i), high[i] - low[i], kStaticRangeLimitDps));
  }
};

}  // namespace

AllanLog allan_of_log(const std::string& path, const AllanLogOptions& o) {
  o.validate();
  LogReader reader(path, o.read);
  std::vector<std::string> names = {"gx", "gy", "gz"};
  for (const char* a : {"ax", "ay", "az"})
    if (std::find(reader.names().begin(), reader.names().end(), a) != reader.names().end()) names.push_back(a);
  // One pass over the file: each column integrated as it streams by; the time step checked.
  std::vector<PhaseSeries> series;
  RateLog block;
  double dt = 0, last_t = NAN, first_t = NAN;
  std::size_t rows = 0;
  StaticCheck still;
  while (reader.next(block)) {
    const std::vector<double>& t = block.t_s();
    if (series.empty()) {
      if (o.rate_hz > 0) {
        dt = 1.0 / o.rate_hz;  // the sample index is the clock
      } else {
        if (t.size() < 2) throw_at(path, block.line_of(0), "need two or more samples to tell the sample rate");
        dt = t[1] - t[0];
      }
      first_t = t[0];
      still.per_mean = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(1.0 / dt)));
      for (std::size_t i = 0; i < names.size(); ++i) series.emplace_back(dt, o.allan.threads);
      const double expected_rows = static_cast<double>(reader.file_size()) /
                                   (static_cast<double>(reader.bytes_read()) / static_cast<double>(t.size()));
      for (PhaseSeries& s : series) s.reserve(static_cast<std::size_t>(expected_rows));  // grows by remapping
    }
    for (std::size_t r = 0; r < t.size() && o.rate_hz == 0; ++r) {
      const double step = r > 0 ? t[r] - t[r - 1] : (std::isnan(last_t) ? dt : t[r] - last_t);
      if (std::abs(step - dt) > 0.01 * dt)
        throw_at(path, block.line_of(r),
                 fmt::format("samples are not evenly spaced: the time step is {:g} s here, {:g} s at the start; "
                             "an Allan deviation needs an unbroken log at one rate (a log with jittery timestamps, "
                             "such as PC time over a serial link, can take --rate-hz)",
                             step, dt));
    }
    last_t = t.back();
    still.add(block);
    for (std::size_t i = 0; i < names.size(); ++i) {
      const std::vector<double>& y = block.column(names[i]);
      series[i].append(y.data(), y.size());
    }
    rows += t.size();
    if (o.read_progress && reader.file_size() > 0)
      o.read_progress(static_cast<double>(reader.bytes_read()) / static_cast<double>(reader.file_size()));
  }
  if (rows == 0) throw_at(path, 0, "no data rows after the header");
  if (rows < 3) throw_at(path, 0, fmt::format("an Allan deviation needs 3 or more samples, the log has {}", rows));
  AllanLog out;
  if (o.rate_hz > 0) {
    // The timestamps must agree with the rate given, on average, within 1 %.
    const double mean_rate_hz = static_cast<double>(rows - 1) / (last_t - first_t);
    if (!(std::abs(mean_rate_hz / o.rate_hz - 1) <= 0.01))
      throw_at(path, 0,
               fmt::format("--rate-hz {:g}: the timestamps give a mean rate of {:.6g} Hz over {} samples, which "
                           "differs by more than 1 %; give the rate the sensor samples at",
                           o.rate_hz, mean_rate_hz, rows));
  }
  still.warn(path, out.warnings);
  const std::vector<std::size_t> clusters = allan_clusters(rows, o.taus);
  out.rows = rows;
  out.tau0_s = dt;
  out.taus = clusters.size();
  for (std::size_t i = 0; i < names.size(); ++i) {
    AllanColumn c;
    c.name = names[i];
    c.accelerometer = names[i][0] == 'a';
    c.rate_hz = 1.0 / dt;
    c.samples = rows;
    c.adev = allan_deviation(series[i], clusters, o.allan);
    for (const AllanPoint& p : c.adev)
      if (!std::isfinite(p.dev) || !std::isfinite(p.dev_high))
        throw_at(path, 0,
                 fmt::format("column '{}': the Allan deviation overflows at tau {:g} s: the values are too large "
                             "for a sensor's output",
                             names[i], p.tau_s));
    if (o.extra) {
      AllanOptions extra = o.allan;
      extra.kind = *o.extra;
      c.extra = allan_deviation(series[i], clusters, extra);
      c.extra_kind = extra.kind;
    }
    c.terms = noise_terms(c.adev);
    out.columns.push_back(std::move(c));
    series[i] = PhaseSeries(dt);  // its memory is no longer needed
    if (o.compute_progress) o.compute_progress(static_cast<double>(i + 1) / static_cast<double>(names.size()));
  }
  return out;
}

}  // namespace gyrocal
