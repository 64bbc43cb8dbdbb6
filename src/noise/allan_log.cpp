// A static log file to Allan deviations: read once, each column integrated as it streams by.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/log/timing.hpp"
#include "gyrocal/noise/allan.hpp"

namespace gyrocal {

std::string to_string(AllanGaps gaps) { return std::string(kAllanGaps.name(gaps)); }

void AllanLogOptions::validate() const {
  allan_clusters(1000, taus);  // a bad spacing throws a usage Error
  allan.validate();
  read.validate();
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

// The stretches of every column, as they stream by: a new one after each gap.
struct Stretches {
  std::vector<std::vector<PhaseSeries>> of;  // column -> stretches
  double dt = 0;
  unsigned threads = 0;
  void start(std::size_t columns) {
    of.resize(columns);
    for (auto& c : of) c.emplace_back(dt, threads);
  }
  void append(const RateLog& block, const std::vector<std::string>& names, std::size_t from, std::size_t to) {
    for (std::size_t i = 0; i < names.size(); ++i) of[i].back().append(block.column(names[i]).data() + from, to - from);
  }
};

}  // namespace

AllanColumn allan_column(const std::vector<const PhaseSeries*>& stretches,
                         const std::string& name,
                         bool accelerometer,
                         const AllanLogOptions& o,
                         const std::string& source,
                         bool with_terms) {
  std::size_t samples = 0, longest_n = 0;
  for (const PhaseSeries* p : stretches) samples += p->samples(), longest_n = std::max(longest_n, p->samples());
  if (longest_n < kMinAllanSamples)
    throw_at(source, 0,
             fmt::format("{} samples: an Allan deviation needs {} or more in an unbroken stretch (5 octaves of tau; "
                         "an hour or more shows the bias instability and the random walk)",
                         longest_n, kMinAllanSamples));
  const std::vector<std::size_t> clusters = allan_clusters(longest_n, o.taus);
  AllanColumn c;
  c.name = name;
  c.accelerometer = accelerometer;
  c.rate_hz = 1.0 / stretches.front()->tau0_s();
  c.samples = samples;
  c.adev = allan_deviation(stretches, clusters, o.allan);
  for (const AllanPoint& p : c.adev)
    if (!std::isfinite(p.dev) || !std::isfinite(p.dev_high))
      throw_at(source, 0,
               fmt::format("column '{}': the Allan deviation overflows at tau {:g} s: the values are too large "
                           "for a sensor's output",
                           name, p.tau_s));
  if (o.extra) {
    AllanOptions extra = o.allan;
    extra.kind = *o.extra;
    c.extra = allan_deviation(stretches, clusters, extra);
    c.extra_kind = extra.kind;
  }
  if (with_terms) c.terms = allan_column_terms(stretches, c, o);
  return c;
}

NoiseTerms allan_column_terms(const std::vector<const PhaseSeries*>& stretches,
                              const AllanColumn& column,
                              const AllanLogOptions& o) {
  std::size_t longest_n = 0;
  for (const PhaseSeries* p : stretches) longest_n = std::max(longest_n, p->samples());
  // The noise terms from one grid whatever --taus asks for (10 taus per decade): the same terms
  // for octave, decade or all, and a fit of a few dozen points however dense the displayed curve.
  const std::vector<std::size_t> term_clusters = allan_clusters(longest_n, "10");
  std::vector<std::size_t> clusters;
  for (const AllanPoint& p : column.adev) clusters.push_back(p.m);
  return noise_terms(clusters == term_clusters ? column.adev : allan_deviation(stretches, term_clusters, o.allan));
}

AllanLog allan_of_log(const std::string& path, const AllanLogOptions& o) {
  o.validate();
  LogReader reader(path, o.read);
  std::vector<std::string> names = {"gx", "gy", "gz"};
  for (const char* a : {"ax", "ay", "az"})
    if (std::find(reader.names().begin(), reader.names().end(), a) != reader.names().end()) names.push_back(a);
  // One pass over the file: each column integrated as it streams by, into a new stretch after
  // each gap; the sample index is the clock within a stretch.
  SampleClock clock(o.rate_hz);
  Stretches st;
  st.threads = o.allan.threads;
  RateLog block;
  std::size_t rows = 0;
  StaticCheck still;
  while (reader.next(block)) {
    const std::vector<double>& t = block.t_s();
    const std::vector<std::size_t> breaks = clock.add(t);
    if (st.of.empty()) {
      if (!(clock.nominal_s() > 0))
        throw_at(path, block.line_of(0), "need two or more samples to tell the sample rate");
      if (o.rate_hz > 0) {
        // The rate given must be the samples': their median interval within 1 % of it (a gap or a
        // dropout does not move a median, as it moves the mean).
        const double median = median_interval_s(t);
        if (median > 0 && !(std::abs(median * o.rate_hz - 1) <= 0.01))
          throw_at(path, 0,
                   fmt::format("--rate-hz {:g}: the samples come every {:.6g} s at their median ({:.6g} Hz), more "
                               "than 1 % away; give the rate the sensor samples at",
                               o.rate_hz, median, 1 / median));
      }
      st.dt = clock.nominal_s();
      still.per_mean = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(1.0 / st.dt)));
      st.start(names.size());
    }
    std::size_t from = 0;
    for (std::size_t b : breaks) {
      st.append(block, names, from, b);
      for (auto& c : st.of) c.emplace_back(st.dt, st.threads);
      from = b;
    }
    st.append(block, names, from, t.size());
    still.add(block);
    rows += t.size();
    if (o.read_progress && reader.file_size() > 0)
      o.read_progress(static_cast<double>(reader.bytes_read()) / static_cast<double>(reader.file_size()));
  }
  if (rows == 0) throw_at(path, 0, "no data rows after the header");
  AllanLog out;
  if (reader.ros_topic()) out.ros_topic = reader.topic();
  still.warn(path, out.warnings);
  // The stretches kept: every one (split, the default) or the longest; too short ones dropped.
  std::vector<std::size_t> kept;
  std::size_t longest = 0;
  for (std::size_t k = 0; k < st.of[0].size(); ++k)
    if (st.of[0][k].samples() > st.of[0][longest].samples()) longest = k;
  for (std::size_t k = 0; k < st.of[0].size(); ++k)
    if (st.of[0][k].samples() >= 3 && (o.gaps == AllanGaps::split || k == longest)) kept.push_back(k);
  const std::size_t longest_n = st.of[0][longest].samples();
  if (longest_n < kMinAllanSamples)
    throw_at(path, 0,
             fmt::format("{} samples{}: an Allan deviation needs {} or more in an unbroken stretch (5 octaves of tau; "
                         "an hour or more shows the bias instability and the random walk)",
                         longest_n, clock.gaps() ? fmt::format(" in the longest unbroken stretch of {}", rows) : "",
                         kMinAllanSamples));
  out.rows = 0;
  for (std::size_t k : kept) out.rows += st.of[0][k].samples();
  out.rows_read = rows;
  out.stretches = kept.size();
  out.tau0_s = st.dt;
  out.timing = clock.describe();
  out.gaps = o.gaps;
  out.longest_stretch_samples = longest_n;
  const std::vector<std::size_t> clusters = allan_clusters(longest_n, o.taus);
  out.taus = clusters.size();
  double terms = 0;
  for (std::size_t m : clusters)
    if (2 * m < longest_n) terms += static_cast<double>(longest_n - 2 * m);
  terms *= static_cast<double>(names.size()) * (o.extra ? 2.0 : 1.0);
  if (terms > o.slow_terms && o.warn_now)
    o.warn_now(
        fmt::format("--taus {}: {} taus over up to {} samples of {} columns, {:.2g} squared differences in all: "
                    "this takes long (the cost grows as taus x samples); a number of taus per decade "
                    "(--taus 100) draws as smooth a curve and gives the same noise terms",
                    o.taus, clusters.size(), longest_n, names.size(), terms));
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::vector<const PhaseSeries*> series;
    for (std::size_t k : kept) series.push_back(&st.of[i][k]);
    AllanColumn c = allan_column(series, names[i], names[i][0] == 'a', o, path);
    out.columns.push_back(std::move(c));
    for (PhaseSeries& p : st.of[i]) p = PhaseSeries(st.dt);  // its memory is no longer needed
    if (o.compute_progress) o.compute_progress(static_cast<double>(i + 1) / static_cast<double>(names.size()));
  }
  return out;
}

}  // namespace gyrocal
