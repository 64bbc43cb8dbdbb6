#include "gyrocal/segment/static_detect.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/number_text.hpp"
#include "gyrocal/log/timing.hpp"

namespace gyrocal {

namespace {

// Prefix sums of x and x^2 for window means and variances in O(1).
struct Moments {
  std::vector<double> s1, s2;
  double origin = 0;  // subtracted before summing, against cancellation
  explicit Moments(const std::vector<double>& x) : s1(x.size() + 1, 0.0), s2(x.size() + 1, 0.0) {
    origin = x.empty() ? 0 : x.front();
    for (std::size_t k = 0; k < x.size(); ++k) {
      const double v = x[k] - origin;
      s1[k + 1] = s1[k] + v;
      s2[k + 1] = s2[k] + v * v;
    }
  }
  // Mean and variance of x[a, b).
  double mean(std::size_t a, std::size_t b) const { return origin + (s1[b] - s1[a]) / static_cast<double>(b - a); }
  double var(std::size_t a, std::size_t b) const {
    const double n = static_cast<double>(b - a);
    const double m = (s1[b] - s1[a]) / n;
    return std::max(0.0, (s2[b] - s2[a]) / n - m * m);
  }
};

// From the median interval, which a gap or a dropout does not move (a mean over the span would).
double sample_rate(const RateLog& log) {
  const double dt = median_interval_s(log.t_s());
  return dt > 0 ? 1.0 / dt : 0;
}

}  // namespace

void StaticOptions::validate() const {
  if (!(window_s >= 0.05 && window_s <= 60)) throw_usage("--static-window-s: expected 0.05 to 60 s");
  if (!(threshold > 1 && threshold <= 1000)) throw_usage("--static-threshold: expected a factor above 1, up to 1000");
  if (!(max_rate_dps > 0 && max_rate_dps <= 100))
    throw_usage("--static-max-rate-dps: expected above 0, up to 100 deg/s");
  if (!(min_static_s > 0 && min_static_s <= 3600)) throw_usage("--min-static-s: expected above 0, up to 3600 s");
  if (!(edge_s >= 0 && edge_s <= 10)) throw_usage("--static-edge-s: expected 0 to 10 s");
}

StaticInterval interval_of(const RateLog& log, std::size_t first, std::size_t last) {
  StaticInterval iv;
  iv.first = first;
  iv.last = last;
  iv.start_s = log.t_s()[first];
  iv.end_s = log.t_s()[last];
  const double n = static_cast<double>(last - first + 1);
  const bool accel = log.has("ax") && log.has("ay") && log.has("az");
  for (int i = 0; i < 3; ++i) {
    auto stats = [&](const std::vector<double>& x, double& mean, double& sd) {
      double s = 0;
      for (std::size_t k = first; k <= last; ++k) s += x[k];
      mean = s / n;
      double v = 0;
      for (std::size_t k = first; k <= last; ++k) v += (x[k] - mean) * (x[k] - mean);
      sd = n > 1 ? std::sqrt(v / (n - 1)) : 0;
    };
    stats(log.raw_dps(i), iv.gyro_mean_dps[i], iv.gyro_sd_dps[i]);
    static const char* const accel_names[] = {"ax", "ay", "az"};
    if (accel) stats(log.column(accel_names[i]), iv.accel_mean_mps2[i], iv.accel_sd_mps2[i]);
  }
  return iv;
}

StaticDetection detect_static(const RateLog& log, const StaticOptions& o) {
  o.validate();
  StaticDetection d;
  const std::size_t n = log.rows();
  d.sample_rate_hz = sample_rate(log);
  if (!(d.sample_rate_hz > 0)) throw_at(log.source, 0, "too few rows to find the static intervals");
  d.has_accel = log.has("ax") && log.has("ay") && log.has("az");
  const std::size_t w = std::max<std::size_t>(5, static_cast<std::size_t>(std::lround(o.window_s * d.sample_rate_hz)));
  if (n < 4 * w)
    throw_at(log.source, 0,
             fmt::format("{} rows: too short to find static intervals with a {:g} s window (at least {} rows)", n,
                         o.window_s, 4 * w));
  std::vector<Moments> m;
  for (int i = 0; i < 3; ++i) m.emplace_back(log.raw_dps(i));
  if (d.has_accel)
    for (const char* name : {"ax", "ay", "az"}) m.emplace_back(log.column(name));
  const std::size_t cols = m.size();

  // The reference: the quietest quarter of the blocks.
  const std::size_t blocks = n / w;
  std::vector<std::pair<double, std::size_t>> rank;
  for (std::size_t b = 0; b < blocks; ++b) {
    double v = 0;
    for (int i = 0; i < 3; ++i) v += m[static_cast<std::size_t>(i)].var(b * w, (b + 1) * w);
    rank.emplace_back(v, b);
  }
  std::sort(rank.begin(), rank.end());
  const std::size_t quiet = std::max<std::size_t>(1, blocks / 4);
  std::vector<double> ref(cols);
  for (std::size_t c = 0; c < cols; ++c) {
    std::vector<double> v;
    for (std::size_t k = 0; k < quiet; ++k) v.push_back(m[c].var(rank[k].second * w, (rank[k].second + 1) * w));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    // A quantised, noiseless column (a simulated accelerometer at rest) has zero variance: one
    // step's uniform variance is the floor.
    ref[c] = std::max(v[v.size() / 2], 1e-12);
  }
  for (int i = 0; i < 3; ++i) {
    double s = 0;
    for (std::size_t k = 0; k < quiet; ++k)
      s += m[static_cast<std::size_t>(i)].mean(rank[k].second * w, (rank[k].second + 1) * w);
    d.rest_rate_dps[i] = s / static_cast<double>(quiet);
    d.gyro_noise_var_dps2[i] = ref[static_cast<std::size_t>(i)];
    if (d.has_accel) d.accel_noise_var_mps4[i] = ref[3 + static_cast<std::size_t>(i)];
  }

  // Static samples: the accelerometer quiet over the centred window (the norm of its variances,
  // against the reference's), and no steady rate; a log without one: every gyro axis quiet.
  const std::size_t h = w / 2;
  std::vector<char> still(n, 0);
  const double accel_ref = d.has_accel ? ref[3] + ref[4] + ref[5] : 0;
  for (std::size_t k = h; k + (w - h) <= n; ++k) {
    const std::size_t a = k - h, b = k - h + w;
    bool ok = true;
    if (d.has_accel) {
      ok = m[3].var(a, b) + m[4].var(a, b) + m[5].var(a, b) < o.threshold * accel_ref;
    } else {
      for (std::size_t c = 0; c < 3 && ok; ++c) ok = m[c].var(a, b) < o.threshold * ref[c];
    }
    for (int i = 0; i < 3 && ok; ++i)
      ok = std::abs(m[static_cast<std::size_t>(i)].mean(a, b) - d.rest_rate_dps[i]) < o.max_rate_dps;
    still[k] = ok;
  }
  const std::size_t edge = static_cast<std::size_t>(std::lround(o.edge_s * d.sample_rate_hz));
  const std::size_t min_rows =
      std::max<std::size_t>(2, static_cast<std::size_t>(std::lround(o.min_static_s * d.sample_rate_hz)));
  for (std::size_t k = 0; k < n;) {
    if (!still[k]) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e + 1 < n && still[e + 1]) ++e;
    // The log's own ends are not motion: keep the rows the window could not centre on.
    std::size_t first = k == h ? 0 : k, last = e + (w - h) == n ? n - 1 : e;
    if (first > 0) first += edge;
    if (last + 1 < n && last >= edge) last -= edge;
    if (last >= first && last - first + 1 >= min_rows) d.intervals.push_back(interval_of(log, first, last));
    k = e + 1;
  }
  return d;
}

std::string static_intervals_csv(const StaticDetection& d) {
  std::string s =
      "first_row,last_row,start_s,end_s,gx_mean_dps,gy_mean_dps,gz_mean_dps,gx_sd_dps,gy_sd_dps,gz_sd_dps,"
      "ax_mean_mps2,ay_mean_mps2,az_mean_mps2,accel_norm_mps2\n";
  // Times to 0.1 ms and rates and forces to 1e-6 of their unit, in the one number form of gyrocal's
  // text files (no trailing zeros; reads back to the rounded value).
  const auto put = [&s](double v, double resolution, char end) {
    append_rounded(s, v, resolution);
    s += end;
  };
  for (const StaticInterval& iv : d.intervals) {
    s += fmt::format("{},{},", iv.first, iv.last);
    put(iv.start_s, 1e-4, ',');
    put(iv.end_s, 1e-4, ',');
    for (int i = 0; i < 3; ++i) put(iv.gyro_mean_dps[i], 1e-6, ',');
    for (int i = 0; i < 3; ++i) put(iv.gyro_sd_dps[i], 1e-6, ',');
    for (int i = 0; i < 3; ++i) put(iv.accel_mean_mps2[i], 1e-6, ',');
    put(iv.accel_mean_mps2.norm(), 1e-6, '\n');
  }
  return s;
}

}  // namespace gyrocal
