// Descriptive statistics shared by the stages: running mean and variance, quantiles, and the
// regression line of one sample against another.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

namespace gyrocal {

// Welford's running mean and variance: one pass, no catastrophic cancellation.
struct RunningStats {
  std::size_t n = 0;
  double mean = 0;
  double m2 = 0;
  void add(double x) {
    ++n;
    const double d = x - mean;
    mean += d / static_cast<double>(n);
    m2 += d * (x - mean);
  }
  // The statistics of both sets of values together (Chan, Golub and LeVeque, 1979: the pairwise
  // update of the mean and the sum of squared deviations).
  void merge(const RunningStats& o) {
    if (o.n == 0) return;
    if (n == 0) {
      *this = o;
      return;
    }
    const double na = static_cast<double>(n), nb = static_cast<double>(o.n), total = na + nb;
    const double d = o.mean - mean;
    mean += d * (nb / total);
    m2 += o.m2 + d * d * (na * nb / total);
    n += o.n;
  }
  double variance() const { return n > 1 ? m2 / static_cast<double>(n - 1) : 0.0; }
  double sd() const { return std::sqrt(variance()); }
};

// The q-quantile (0 <= q <= 1) of values sorted ascending, by linear interpolation between order
// statistics (type 7 of Hyndman and Fan, 1996: h = q (n - 1), x[floor h] + frac(h) (x[floor h + 1]
// - x[floor h])). The values must not be empty.
double quantile_sorted(const std::vector<double>& sorted, double q);
// The same for values in any order (a sorted copy is made).
double quantile(std::vector<double> values, double q);
// The order statistic at index n / 2 of n values: the median for odd n, the upper of the two
// middle values for even n (a value of the sample, as a robust location or scale estimate
// needs); 0 for no values. O(n) by selection.
double upper_median(std::vector<double> values);

// Whether a gyro senses an input, from the output change it gives against the change its
// nominal scale factor predicts. Two forms are in use:
//   reaches_fraction: the change is at least `fraction` of the expected one (IEEE Std 528's
//     threshold criterion, 50 %; gyrocal metrics);
//   within_fraction: the change is within `fraction` of the expected one on either side (the
//     calibration curve's sensed points in gyrocal reproduce and the table model).
inline bool reaches_fraction(double change, double expected_change, double fraction) {
  return change / expected_change >= fraction;
}
inline bool within_fraction(double change, double expected_change, double fraction) {
  return std::abs(change - expected_change) <= fraction * std::abs(expected_change);
}

// Regression statistics of y against t: correlation R and the least-squares line
// y = slope t + offset.
struct Regression {
  double r = 0, slope = 0, offset = 0;
  std::size_t n = 0;
};
Regression regress(const std::vector<double>& t, const std::vector<double>& y);

// The same, one pair at a time (Welford's co-moments: one pass, no cancellation), for samples too
// many to keep.
struct RunningRegression {
  std::size_t n = 0;
  double mean_t = 0, mean_y = 0, stt = 0, syy = 0, sty = 0;
  void add(double t, double y) {
    ++n;
    const double dt = t - mean_t, dy = y - mean_y;
    mean_t += dt / static_cast<double>(n);
    mean_y += dy / static_cast<double>(n);
    stt += dt * (t - mean_t);
    syy += dy * (y - mean_y);
    sty += dt * (y - mean_y);
  }
  Regression result() const;
};

}  // namespace gyrocal
