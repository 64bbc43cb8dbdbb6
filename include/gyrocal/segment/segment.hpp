// Segmentation: from a log to plateau means (the paper's Table 1).
//
// With true-rate columns (wx, wy, wz) a plateau is a run of constant table rate lasting at least
// min_hold_s. Without them, the plan gives the order and the nominal timing of the holds; the
// rate changes detected in the gyro signal itself fix the log's time offset and clock scale
// (a robust vote over all pairs of detected and planned changes, then a least-squares line
// through the matched pairs), since many tables do not log their rate. Blind or zero-rate
// steps need no visible change: they are placed by the plan's timing. Either way settle_s is
// dropped at each end of a hold (ramp, filter and table settling), and saturated samples are
// left out with a warning.
#pragma once

#include <string>
#include <vector>

#include "gyrocal/log/log.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

struct SegmentOptions {
  double settle_s = 2.0;             // dropped at each end of every hold, s
  double min_hold_s = 10.0;          // shorter constant-rate runs (rests) are not plateaus, s
  std::size_t min_samples = 20;      // a plateau with fewer usable samples is an error
  double full_scale_dps = 250.0;     // |output| at or beyond this is saturated, deg/s
  double rate_tolerance_dps = 1e-3;  // true-rate samples within this belong to one run, deg/s
  // By plan timing, a plan that explains fewer than half of the planned or of the detected rate
  // changes is refused; with this it is a warning.
  bool accept_plan_mismatch = false;
  void validate() const;  // throws a usage Error naming the first setting out of range
};

// Where the plateaus came from.
enum class SegmentMethod {
  true_rate,    // runs of constant wx, wy, wz ("true-rate columns")
  plan_timing,  // the plan's timeline placed in the log by its rate changes ("plan timing matched to the gyro signal")
};
std::string to_string(SegmentMethod method);

struct SegmentResult {
  PlateauTable table;
  std::vector<std::string> warnings;
  SegmentMethod method = SegmentMethod::true_rate;
  // Plan alignment (without true-rate columns): log time = offset + scale * plan time.
  double offset_s = 0, clock_scale = 1, alignment_rms_s = 0;
  std::size_t changes_detected = 0, changes_matched = 0, changes_planned = 0;
};

// plan may be null when the log has true-rate columns.
SegmentResult segment(const RateLog& log, const RatePlan* plan, const SegmentOptions& options = {});
// The same, the same result, from a log file read in blocks (read_log's formats and options;
// read.progress is called over the whole work). With true-rate columns it reads the file once and
// holds settle_s of samples; by plan timing it reads it twice, holding the gyro's 0.1 s means
// and the change detection's sums on them in between (about 100 bytes per 0.1 s of log: 92 MB at
// the peak for a day).
SegmentResult segment_file(const std::string& path,
                           const LogReadOptions& read,
                           const RatePlan* plan,
                           const SegmentOptions& options = {});

}  // namespace gyrocal
