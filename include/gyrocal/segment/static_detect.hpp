// Static intervals of a hand-held session: where the sensor rests between motions.
//
// The detector needs no annotation. It computes, around every sample, the variance of each of
// gx, gy, gz (and ax, ay, az when the log has them) over a centred window of window_s. Its
// reference is the noise of the session's quietest stretch: the log is cut into blocks of
// window_s, ranked by their summed gyro variance, and the median of each column's variance over
// the quietest quarter of the blocks is taken as that column's noise variance (a session that is
// at rest a quarter of its time or more, as every calibration procedure is, makes these pure
// noise). A sample is static when the accelerometer's window variance (the sum over its axes, as
// Tedaldi et al. 2014 use it) is below threshold times the reference's, and its window's mean
// rate is within max_rate_dps of the reference blocks' mean: a pose held by hand trembles in the
// gyro long before gravity's direction moves. Without an accelerometer, each gyro axis' window
// variance must be below threshold times its reference instead.
// Runs of static samples lasting min_static_s or more, with edge_s dropped at each end, are the
// intervals.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "gyrocal/log/log.hpp"

namespace gyrocal {

struct StaticOptions {
  double window_s = 0.5;      // the variance window, s
  double threshold = 3;       // multiples of the reference noise variance
  double max_rate_dps = 1.0;  // a window's mean rate may differ from the rest's by this, deg/s
  double min_static_s = 1.0;  // shorter runs are not intervals, s
  double edge_s = 0.1;        // dropped at each end of a run, s
  void validate() const;      // throws a usage Error naming the first setting out of range
};

struct StaticInterval {
  std::size_t first = 0, last = 0;  // data rows, both included
  double start_s = 0, end_s = 0;
  Eigen::Vector3d gyro_mean_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_sd_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mean_mps2 = Eigen::Vector3d::Zero();  // zero when the log has no accelerometer
  Eigen::Vector3d accel_sd_mps2 = Eigen::Vector3d::Zero();
  std::size_t samples() const { return last - first + 1; }
};

struct StaticDetection {
  std::vector<StaticInterval> intervals;
  Eigen::Vector3d gyro_noise_var_dps2 = Eigen::Vector3d::Zero();   // the reference, per axis
  Eigen::Vector3d accel_noise_var_mps4 = Eigen::Vector3d::Zero();  // the reference, per axis
  Eigen::Vector3d rest_rate_dps = Eigen::Vector3d::Zero();         // the reference blocks' mean rate
  double sample_rate_hz = 0;
  bool has_accel = false;
};

StaticDetection detect_static(const RateLog& log, const StaticOptions& options = {});

// The statistics of rows [first, last] of a log as an interval (a hand-annotated part).
StaticInterval interval_of(const RateLog& log, std::size_t first, std::size_t last);

// The intervals as CSV, one per line: name-free rows for a plot (start_s, end_s, means, sds).
std::string static_intervals_csv(const StaticDetection& detection);

}  // namespace gyrocal
