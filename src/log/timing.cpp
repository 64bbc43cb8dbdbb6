#include "gyrocal/log/timing.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

namespace gyrocal {

std::string time_goes_back(double t_s, double previous_s, std::string_view clock) {
  return fmt::format("time goes back or repeats (t = {:.9g} s after {:.9g} s): expected {} to increase", t_s,
                     previous_s, clock);
}

double median_interval_s(const std::vector<double>& t) {
  if (t.size() < 2) return 0;
  const std::size_t n = std::min<std::size_t>(t.size() - 1, 10000);
  std::vector<double> d(n);
  for (std::size_t i = 0; i < n; ++i) d[i] = t[i + 1] - t[i];
  std::nth_element(d.begin(), d.begin() + static_cast<long>(n / 2), d.end());
  return d[n / 2];
}

std::vector<std::size_t> SampleClock::add(const std::vector<double>& t) {
  std::vector<std::size_t> breaks;
  if (t.empty()) return breaks;
  if (nominal_s_ == 0) nominal_s_ = rate_hz_ > 0 ? 1.0 / rate_hz_ : median_interval_s(t);
  if (samples_ == 0) first_s_ = t.front();
  for (std::size_t r = 0; r < t.size(); ++r) {
    if (samples_ + r == 0) continue;
    const double prev = r > 0 ? t[r - 1] : last_s_;
    const double step = t[r] - prev;
    if (nominal_s_ > 0 && step > kGapFactor * nominal_s_) {
      breaks.push_back(r);
      ++gaps_;
      gap_time_s_ += step - nominal_s_;
      longest_gap_s_ = std::max(longest_gap_s_, step);
      continue;
    }
    if (nominal_s_ > 0) {
      const double j = std::abs(step / nominal_s_ - 1);
      jitter_sum2_ += j * j;
      jitter_max_ = std::max(jitter_max_, j);
      ++intervals_;
    }
  }
  samples_ += t.size();
  last_s_ = t.back();
  return breaks;
}

double SampleClock::jitter_rms() const {
  return intervals_ ? std::sqrt(jitter_sum2_ / static_cast<double>(intervals_)) : 0;
}

std::string SampleClock::describe() const {
  std::string s = fmt::format("{:.6g} Hz nominal ({})", nominal_s_ > 0 ? 1.0 / nominal_s_ : 0.0,
                              rate_hz_ > 0 ? "--rate-hz" : "the median interval");
  if (gaps_ == 0)
    s += "; no gaps";
  else
    s += fmt::format("; {} gap{} ({:.4g} s lost, the longest {:.4g} s)", gaps_, gaps_ == 1 ? "" : "s", gap_time_s_,
                     longest_gap_s_);
  // Below a part in 10^6 the jitter is the decimal timestamps' rounding: none.
  const auto percent = [](double f) { return f < 1e-6 ? 0.0 : 100 * f; };
  s += fmt::format("; jitter {:.3g} % RMS, {:.3g} % at most", percent(jitter_rms()), percent(jitter_max_));
  return s;
}

}  // namespace gyrocal
