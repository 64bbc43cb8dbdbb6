// The sample clock of a log as it streams by: its nominal interval, the gaps where samples were
// lost, and the jitter of the timestamps about the nominal interval.
//
// A sensor samples at a fixed rate; its timestamps do not always say so. A logger's start, a
// dropout, a USB or serial link that delivers samples in bunches, a PC clock: each makes the
// intervals differ from the nominal one. The nominal interval is the rate given, or the median of
// the first block's intervals (a start gap or a dropout does not move a median). An interval of
// more than kGapFactor nominal intervals is a gap (a sample or more lost there); every other one is
// jitter about the nominal interval, which the sample index, the sensor's own clock, absorbs.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace gyrocal {

inline constexpr double kGapFactor = 1.5;

class SampleClock {
 public:
  // rate_hz > 0: the nominal rate; 0: found from the first block.
  explicit SampleClock(double rate_hz = 0) : rate_hz_(rate_hz) {}
  // The next block's times (increasing, after the previous block's); returns the rows of the block
  // that follow a gap.
  std::vector<std::size_t> add(const std::vector<double>& t);

  double nominal_s() const { return nominal_s_; }  // 0 until the first block with two samples
  std::size_t samples() const { return samples_; }
  std::size_t gaps() const { return gaps_; }
  double gap_time_s() const { return gap_time_s_; }  // the time lost in the gaps, beyond a nominal interval each
  double longest_gap_s() const { return longest_gap_s_; }
  // The timestamps' deviation from the nominal interval, as a fraction of it, over the intervals
  // that are not gaps: RMS and largest.
  double jitter_rms() const;
  double jitter_max() const { return jitter_max_; }
  double first_s() const { return first_s_; }
  double last_s() const { return last_s_; }
  // "100 Hz nominal (the median interval); 2 gaps (0.35 s lost, the longest 0.3 s); jitter 0.4 % RMS".
  std::string describe() const;

 private:
  double rate_hz_;
  double nominal_s_ = 0;
  double first_s_ = 0, last_s_ = 0;
  std::size_t samples_ = 0, intervals_ = 0, gaps_ = 0;
  double gap_time_s_ = 0, longest_gap_s_ = 0;
  double jitter_sum2_ = 0, jitter_max_ = 0;
};

// The median of the first (up to) 10000 intervals of t, in s; 0 when t has fewer than 2 samples.
double median_interval_s(const std::vector<double>& t);

// The one refusal of a time that does not increase, for every reader: "time goes back or repeats
// (t = 1.5 s after 2 s): expected <clock> to increase", the times to 9 significant digits.
std::string time_goes_back(double t_s, double previous_s, std::string_view clock = "t");

}  // namespace gyrocal
