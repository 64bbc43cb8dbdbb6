// Allan deviation of a static log and the noise terms read from it (IEEE Std 952-1997 Annex C;
// estimators and confidence intervals as NIST SP 1065, "Handbook of Frequency Stability
// Analysis", Riley 2008).
//
// Rate samples y_i (deg/s for a gyro, m/s^2 for an accelerometer) at interval tau0 are integrated
// to the "phase" x_k = tau0 sum_{i<k} (y_i - c), one double per sample (c, the first block's mean,
// keeps the sums small and cancels in every difference). For a cluster of m samples,
// tau = m tau0 and, with N = n + 1 phase points,
//
//   overlapping   AVAR = sum_{k=0}^{N-2m-1} (x_{k+2m} - 2 x_{k+m} + x_k)^2 / (2 tau^2 (N - 2m))
//   plain         the same sum over k = 0, m, 2m, ... (non-overlapping clusters)
//   modified      MVAR = sum_{j=0}^{N-3m} (sum_{i=j}^{j+m-1} (x_{i+2m} - 2 x_{i+m} + x_i))^2
//                        / (2 m^2 tau^2 (N - 3m + 1))
//
// each tau in one pass over x (the inner sum of MVAR is kept as a running sum). Confidence
// intervals: the dominant power-law noise at each tau is identified from the lag-1
// autocorrelation of the phase decimated to that tau (Riley and Greenhall 2004; SP 1065 5.6), the
// equivalent degrees of freedom follow from the Howe, Allan and Barnes approximations for that
// noise (SP 1065 Table 5; the plain deviation takes them with m = 1 on the decimated series, the
// modified one uses the overlapping figures, an approximation), and the interval is
// AVAR edf / chi^2 at the two tails.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/core/buffer.hpp"
#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/json_fwd.hpp"
#include "gyrocal/log/log.hpp"

namespace gyrocal {

enum class AllanKind { overlapping, plain, modified };

// Cluster sizes for n rate samples: "octave" (1, 2, 4, ...), "decade" (1, 2, 5, 10, 20, 50, ...),
// "all" (every m; O(n^2) work), or a whole number of log-spaced sizes per decade. Every m
// leaves at least two clusters (m <= (n - 1) / 2). Throws a usage Error on anything else.
std::vector<std::size_t> allan_clusters(std::size_t n, const std::string& spacing);

// The integrated rate, built block by block, in memory of its own (io.hpp's DoubleBuffer): one
// double per sample.
class PhaseSeries {
 public:
  // threads: the cores a large block's prefix sum may use (0: all); the result does not depend on it.
  explicit PhaseSeries(double tau0_s = 1.0, unsigned threads = 0);
  void append(const double* y, std::size_t n);
  double tau0_s() const { return tau0_s_; }
  std::size_t samples() const { return size_ - 1; }
  const double* phase() const { return data_.data(); }  // size() points, phase()[0] = 0
  std::size_t size() const { return size_; }
  void reserve(std::size_t samples);

 private:
  double tau0_s_;
  unsigned threads_;
  DoubleBuffer data_;
  std::size_t size_ = 0;
  double offset_ = 0, sum_ = 0, carry_ = 0;  // Neumaier-compensated running sum
  bool has_offset_ = false;
};

struct AllanPoint {
  std::size_t m = 0;
  double tau_s = 0;
  double dev = 0;                    // in the rate's unit
  double dev_low = 0, dev_high = 0;  // confidence interval
  double edf = 0;                    // equivalent degrees of freedom
  int alpha = 0;          // identified noise: 2 white PM, 1 flicker PM, 0 white FM, -1 flicker FM, -2 random-walk FM
  std::size_t terms = 0;  // squared differences summed
};

struct AllanOptions {
  AllanKind kind = AllanKind::overlapping;
  double confidence = 0.683;  // of the interval (0.683: 1 sigma)
  unsigned threads = 0;       // 0: all hardware threads
  void validate() const;      // throws a usage Error naming the first setting out of range
};

std::vector<AllanPoint> allan_deviation(const PhaseSeries& x,
                                        const std::vector<std::size_t>& clusters,
                                        const AllanOptions& options = {});
// The same over several unbroken stretches of one sensor's log (a log split at its gaps): each
// tau's squared differences pooled over the stretches long enough for it, and the degrees of
// freedom added (the stretches are independent).
std::vector<AllanPoint> allan_deviation(const std::vector<const PhaseSeries*>& stretches,
                                        const std::vector<std::size_t>& clusters,
                                        const AllanOptions& options = {});

// Equivalent degrees of freedom of the overlapping Allan variance (SP 1065 Table 5) for noise
// alpha, cluster size m and N phase points. Exposed for tests.
double allan_edf(int alpha, double m, double N);

// The noise terms of IEEE Std 952's model, in the rate's unit u (deg/s or m/s^2) and seconds:
//   sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2
// Read off the curve: Q at tau = sqrt(3) on a -1 line, N at tau = 1 s on a -1/2 line, K at
// tau = 3 s on a +1/2 line, R at tau = sqrt(2) on a +1 line (each line of fixed slope through the
// three points nearest that tau of the stretch of the curve whose local slope is within 1/4 of
// it, weighted by edf), B as the curve's minimum / 0.664 with its tau; Q and N are looked for
// before the minimum, K and R after it, as IEEE Std 952 draws them. Also all five from a
// non-negative least-squares fit of the model to the curve, each point weighted by the inverse
// of its relative variance 2 / edf plus (10 %)^2 for what the model leaves out. A sensor's
// low-pass filter bends the shortest taus below the model: readings and fit start after a
// first peak of the curve at tau <= 1 s, and the fit at the first stretch the model explains
// (quantisation or white noise) when there is one.
struct NoiseReading {
  std::optional<double> value;          // absent: the log cannot support it, and note says why
  double tau_s = 0;                     // where it was read (B: the minimum's tau)
  double from_tau_s = 0, to_tau_s = 0;  // the stretch of the curve with the term's slope
  std::size_t points = 0;               // curve points the reading rests on
  bool upper_bound = false;             // B when the curve is still falling at the longest tau
  std::string note;
};

// The factor by which a point's interval is widened when the fitted model is checked against it:
// the 10 % the fit's weights allow for what the five-term model leaves out.
inline constexpr double kFitAllowance = 1.1;

struct NoiseTerms {
  NoiseReading quantization;      // Q, u s
  NoiseReading white;             // N, u / sqrt(Hz) = u sqrt(s)
  NoiseReading bias_instability;  // B, u
  NoiseReading random_walk;       // K, u / sqrt(s)
  NoiseReading ramp;              // R, u / s
  // The weighted fit of the whole model (each >= 0; 0 when the curve gives that term no weight).
  double fit_quantization = 0, fit_white = 0, fit_bias_instability = 0, fit_random_walk = 0, fit_ramp = 0;
  // The stretch of the curve the fit explains: every point in it has the model's deviation within
  // its interval widened by kFitAllowance. fit_note says which taus are left out, when any are.
  double fit_from_tau_s = 0, fit_to_tau_s = 0;
  std::string fit_note;
  // sigma(tau) of the fitted model.
  double model_dev(double tau_s) const;
};

NoiseTerms noise_terms(const std::vector<AllanPoint>& overlapping_adev);

// One analysed column: its curves and terms.
struct AllanColumn {
  std::string name;            // gx, ..., ax, ...
  bool accelerometer = false;  // unit m/s^2, else deg/s
  double rate_hz = 0;
  std::size_t samples = 0;
  std::vector<AllanPoint> adev;   // overlapping
  std::vector<AllanPoint> extra;  // plain or modified, when asked
  std::optional<AllanKind> extra_kind;
  NoiseTerms terms;
};

// What an Allan analysis does with a log's gaps (log/timing.hpp): split it there and pool the
// unbroken stretches, or take the longest stretch alone.
enum class AllanGaps { split, longest };
inline constexpr EnumTable<AllanGaps, 2> kAllanGaps{"gap handling",
                                                    {{{AllanGaps::split, "split"}, {AllanGaps::longest, "longest"}}}};
std::string to_string(AllanGaps gaps);

// The fewest samples of an unbroken stretch an analysis takes: 5 octaves of tau.
inline constexpr std::size_t kMinAllanSamples = 64;

// The analysis of a static log file, read once in blocks: gx, gy, gz (and ax, ay, az where the
// log has them) each integrated to phase as the file streams by, then their curves and terms.
// The sample index is the clock at the nominal rate (the rate given, or the median interval):
// timestamps that jitter about it are the link's, not the sensor's. A gap (an interval of more
// than 1.5 nominal ones) ends an unbroken stretch.
struct AllanLogOptions {
  std::string taus = "octave";     // cluster times of the curve shown: allan_clusters' spacing
  AllanOptions allan;              // the overlapping deviation's interval and threads
  std::optional<AllanKind> extra;  // also the plain or the modified deviation
  LogReadOptions read;             // how the log is read: counts, a binary log's stream, --start-s, --end-s
  // > 0: the nominal rate (Hz); the samples' median interval must agree within 1 %.
  double rate_hz = 0;
  AllanGaps gaps = AllanGaps::split;
  std::function<void(double fraction_done)> read_progress, compute_progress;
  // Told at once, before the deviations are computed, when they will take long: the overlapping
  // deviation sums a squared second difference per sample at every tau, so its cost grows as
  // taus x samples; more than slow_terms in all (about a minute on two cores, README) warns.
  std::function<void(const std::string& warning)> warn_now;
  double slow_terms = 1e12;
  void validate() const;  // a bad spacing or confidence: a usage Error
};

// A log is taken as static unless its true-rate columns exceed kStaticTrueRateLimitDps or the
// one-second means of a gyro axis span more than kStaticRangeLimitDps (a consumer MEMS gyro's
// bias drifts by far less at rest; a turn by hand or by table moves them by tens of deg/s).
inline constexpr double kStaticTrueRateLimitDps = 0.1;
inline constexpr double kStaticRangeLimitDps = 1.0;

struct AllanLog {
  std::vector<AllanColumn> columns;
  std::vector<std::string> warnings;  // signs that the log is not static
  std::size_t rows = 0;               // the samples analysed
  std::size_t rows_read = 0;          // the samples read (in the time window)
  std::size_t stretches = 1;          // the unbroken stretches analysed
  std::size_t longest_stretch_samples = 0;
  AllanGaps gaps = AllanGaps::split;
  std::string timing;     // the clock: nominal rate, gaps, jitter (SampleClock::describe)
  std::string ros_topic;  // the bag's Imu topic read, when the log is a ROS bag
  double tau0_s = 0;      // the sample interval
  std::size_t taus = 0;   // cluster times per column
};
// Throws a data Error when the longest unbroken stretch has fewer than kMinAllanSamples samples.
AllanLog allan_of_log(const std::string& path, const AllanLogOptions& options = {});

// One column's curves and terms from the unbroken stretches of its phase (all of one tau0), as
// allan_of_log computes every column: the curve at options.taus for the longest stretch's samples,
// the extra kind when asked, the noise terms from 10 taus per decade whatever options.taus is.
// options.read, rate_hz, gaps and the callbacks are not used. source names the data in errors:
// fewer than kMinAllanSamples samples in the longest stretch, a deviation that overflows.
// Without with_terms the column's terms are left empty, for allan_column_terms to fill later.
AllanColumn allan_column(const std::vector<const PhaseSeries*>& stretches,
                         const std::string& name,
                         bool accelerometer,
                         const AllanLogOptions& options,
                         const std::string& source,
                         bool with_terms = true);
// The noise terms of a column allan_column made from the same stretches and options.
NoiseTerms allan_column_terms(const std::vector<const PhaseSeries*>& stretches,
                              const AllanColumn& column,
                              const AllanLogOptions& options);

// {"gx": {"unit", "rate_hz", "samples", "tau_s", "adev", "adev_low", "adev_high", "edf",
// "noise_alpha", terms with units in their keys, "notes"}, ...}
Json allan_to_json(const std::vector<AllanColumn>& columns);
std::string allan_table(const std::vector<AllanColumn>& columns);
// The calibration tools' imu.yaml (noise densities and random walks in rad/s and m/s^2 units,
// update rate): the largest of the axes, for the sensors the log has. Throws when the log shows
// no white noise. A log too short to show the random walk gets a conservative value: the upper
// bound K <= adev_high(tau_max) sqrt(3 / tau_max), marked as a bound in a comment and added to
// warnings; strict throws instead. topic: the log's ROS topic, or empty (then /imu0, marked as a
// placeholder). A log without the accelerometer is refused: the file's readers need its noise too.
std::string kalibr_imu_yaml(const std::vector<AllanColumn>& columns,
                            const std::string& topic,
                            bool strict = false,
                            std::vector<std::string>* warnings = nullptr);

}  // namespace gyrocal
