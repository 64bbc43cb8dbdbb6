// Placing a rate plan in a log that has no true-rate columns: the rate changes the gyro signal
// shows (found as the log streams by), the offset between plan and log time by vote, the log's
// clock fitted to the matched changes, and the check that the plan explains the log. Internal to
// the segment stage (segment.cpp streams the blocks and places the plateaus).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "gyrocal/log/log.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/segment/segment.hpp"

namespace gyrocal::internal {

// A planned hold: its axis and rate, and its span (plan time, or log time once placed), before
// the settle margin.
struct Hold {
  int axis;
  double rate_dps;
  double begin_s, end_s;
};

// A rate change: when, on which axis it is largest, and its direction there.
struct Change {
  double t_s;
  int axis;
  int sign;
  double size_dps = 0;  // magnitude of the step (planned: the rate)
};

// The median of a non-negative quantity from a histogram in bounded memory: 200 bins per decade
// from 1e-12 up (values below, and zero, in a bin of their own), so that the median is known to
// within 0.6 % (half a bin) however long the log.
class MedianHistogram {
 public:
  void add(double v) {
    ++count_;
    if (!(v >= kLow)) {
      ++zero_;
      return;
    }
    const auto bin = static_cast<std::size_t>(std::log10(v / kLow) * kPerDecade);
    if (bin >= bins_.size()) bins_.resize(bin + 1, 0);
    ++bins_[bin];
  }
  // The value of rank count / 2 (0-based) of the sorted values: the upper median.
  double upper_median() const {
    if (count_ == 0) return 0;
    const std::size_t rank = count_ / 2;
    if (rank < zero_) return 0;
    std::size_t seen = zero_;
    for (std::size_t b = 0; b < bins_.size(); ++b) {
      seen += bins_[b];
      if (seen > rank) return kLow * std::pow(10.0, (static_cast<double>(b) + 0.5) / kPerDecade);
    }
    return kLow * std::pow(10.0, static_cast<double>(bins_.size()) / kPerDecade);
  }

 private:
  static constexpr double kLow = 1e-12, kPerDecade = 200;
  std::vector<std::size_t> bins_;
  std::size_t zero_ = 0, count_ = 0;
};

// Rate changes in the gyro signal, found as the log streams by, in memory bounded by a window of
// the 0.1 s block means: peaks of the difference between the mean output in the half second
// after and the half second before each block's start, as large as 10 times the noise of that
// difference (and 0.3 deg/s at the least). The noise of a block mean is from the median
// absolute successive difference (robust to the steps), from a histogram.
class ChangeDetector {
 public:
  explicit ChangeDetector(double sample_rate_hz)
      : block_(std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(0.1 * sample_rate_hz)))) {}

  void add(const RateLog& b) {
    const auto& t = b.t_s();
    const std::vector<double>* g[3] = {&b.raw_dps(0), &b.raw_dps(1), &b.raw_dps(2)};
    if (!t.empty() && std::isnan(begin_s)) begin_s = t.front();
    if (!t.empty()) end_s = t.back();
    for (std::size_t r = 0; r < t.size(); ++r) {
      if (count_ == 0) first_ = t[r];
      for (std::size_t i = 0; i < 3; ++i) sum_[i] += (*g[i])[r];
      if (++count_ == block_) {
        std::array<double, 3> m;
        for (std::size_t i = 0; i < 3; ++i) m[i] = sum_[i] / static_cast<double>(block_);
        add_mean(first_, m);
        sum_ = {0, 0, 0};
        count_ = 0;
      }
    }
  }

  // The changes, in time order.
  std::vector<Change> finish() {
    if (blocks_ < 2 * kHalf + 2) return {};
    for (std::size_t p = decided_; p + kHalf <= blocks_; ++p) decide(p);
    const double threshold = threshold_now();
    std::vector<Change> out;
    for (const Change& c : candidates_)
      if (c.size_dps >= threshold) out.push_back(c);
    return out;
  }

  double begin_s = NAN, end_s = NAN;  // the log's first and last sample

 private:
  static constexpr std::size_t kHalf = 5;              // blocks on each side: 0.5 s
  static constexpr std::size_t kRing = 4 * kHalf + 2;  // blocks kept: enough for a score and its peak test
  static constexpr std::size_t kMaxCandidates = std::size_t{1} << 16;

  double threshold_now() const {
    double noise = 0;
    for (const MedianHistogram& h : noise_) noise = std::max(noise, 1.4826 * h.upper_median() / std::sqrt(2.0));
    return std::max(kFloorDps, 10.0 * noise * std::sqrt(2.0 / static_cast<double>(kHalf)));
  }

  void add_mean(double t, const std::array<double, 3>& m) {
    const std::size_t k = blocks_++;
    if (k > 0)
      for (std::size_t i = 0; i < 3; ++i) noise_[i].add(std::abs(m[i] - mean_[(k - 1) % kRing][i]));
    mean_[k % kRing] = m;
    t_[k % kRing] = t;
    score_[k % kRing] = 0;
    // Block b's score needs the means of b - kHalf .. b + kHalf - 1; its peak test the scores of
    // b - kHalf .. b + kHalf.
    if (k + 1 < 2 * kHalf) return;
    const std::size_t b = k + 1 - kHalf;
    double s2 = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      double after = 0, before = 0;
      for (std::size_t j = 0; j < kHalf; ++j) {
        after += mean_[(b + j) % kRing][i];
        before += mean_[(b - kHalf + j) % kRing][i];
      }
      step_[b % kRing][i] = (after - before) / kHalf;
      s2 += step_[b % kRing][i] * step_[b % kRing][i];
    }
    score_[b % kRing] = std::sqrt(s2);
    if (b >= 2 * kHalf) decide(b - kHalf);
  }

  // Block p (its score known, and those of the kHalf blocks after it that the log has).
  void decide(std::size_t p) {
    decided_ = p + 1;
    if (p < kHalf) return;
    const double sp = score_[p % kRing];
    if (sp < kFloorDps) return;
    const std::size_t scored_to = blocks_ - kHalf;  // the last block scored
    for (std::size_t c = p - kHalf; c <= std::min(blocks_ - 1, p + kHalf); ++c) {
      const double sc = c >= kHalf && c <= scored_to ? score_[c % kRing] : 0.0;
      if (c != p && !(sc < sp || (sc == sp && c > p))) return;
    }
    int axis = 0;
    const std::array<double, 3>& st = step_[p % kRing];
    for (int i = 1; i < 3; ++i)
      if (std::abs(st[static_cast<std::size_t>(i)]) > std::abs(st[static_cast<std::size_t>(axis)])) axis = i;
    candidates_.push_back({t_[p % kRing], axis, st[static_cast<std::size_t>(axis)] > 0 ? 1 : -1, sp});
    if (candidates_.size() > kMaxCandidates) {  // a noisy log: the peaks below the noise so far go
      const double threshold = threshold_now();
      std::erase_if(candidates_, [&](const Change& c) { return c.size_dps < threshold; });
    }
  }

  static constexpr double kFloorDps = 0.3;
  std::size_t block_;
  std::array<double, 3> sum_ = {0, 0, 0};
  std::size_t count_ = 0;
  double first_ = 0;
  std::size_t blocks_ = 0, decided_ = 0;
  std::array<std::array<double, 3>, kRing> mean_{}, step_{};
  std::array<double, kRing> t_{}, score_{};
  std::array<MedianHistogram, 3> noise_;
  std::vector<Change> candidates_;
};

// The plan's holds, in plan time, and its rate changes at the ramp centres.
struct PlannedChanges {
  std::vector<Hold> holds;
  std::vector<Change> changes;
};
PlannedChanges planned_changes(const RatePlan& plan);

// log time = offset_s + scale * plan time, from the planned changes matched to detected ones.
struct ClockFit {
  double offset_s = 0, scale = 1;
  double rms_s = 0;             // of the matched changes about the fit
  std::size_t matched = 0;      // planned changes matched to a detected one
  std::vector<bool> explained;  // each detected change: matched to a planned one
};

// Changes of the same axis and direction, planned and detected, within this much of the offset.
inline constexpr double kMatchWindowS = 1.0;

// The offset (log time - plan time) that lines up the most planned changes with detected ones
// of the same axis and direction within kMatchWindowS: the median of the largest such cluster.
double vote_offset(const std::vector<Change>& planned, const std::vector<Change>& detected, const std::string& source);

// Each planned change matched to the nearest detected one of its kind within kMatchWindowS of
// offset0, and the clock fitted by least squares when the matches span 10 s or more (else the
// offset alone).
ClockFit fit_clock(const std::vector<Change>& planned, const std::vector<Change>& detected, double offset0);

// The holds in log time, with the fit recorded in result; refused when too few changes match or
// the clock is off by more than 1 %, and (unless options.accept_plan_mismatch) when the plan
// explains too few of the log's changes. detector: the log's changes, finished.
std::vector<Hold> align_plan(const RatePlan& plan,
                             ChangeDetector& detector,
                             const SegmentOptions& options,
                             const std::string& source,
                             SegmentResult& result);

}  // namespace gyrocal::internal
