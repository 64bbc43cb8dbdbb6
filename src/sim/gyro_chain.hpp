// The MEMS gyro's signal chain (device.hpp), shared by the rate-table and the hand-held
// simulators: per-axis response, scale and cross-axis matrix, bias with its temperature terms and
// drift, white noise, the low-pass filter at the internal rate, and the output's range and step.
// Private to the sim stage.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "gyrocal/core/random.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/sim/device.hpp"

namespace gyrocal::sim_internal {

// 2nd-order Butterworth low-pass by the bilinear transform, transposed direct form II.
struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0, z1 = 0, z2 = 0;
  Biquad() = default;
  Biquad(double cutoff_hz, double rate_hz) {
    const double k = std::tan(kPi * cutoff_hz / rate_hz);
    const double q = M_SQRT1_2;
    const double norm = 1.0 / (1.0 + k / q + k * k);
    b0 = k * k * norm;
    b1 = 2.0 * b0;
    b2 = b0;
    a1 = 2.0 * (k * k - 1.0) * norm;
    a2 = (1.0 - k / q + k * k) * norm;
  }
  void settle(double x) {  // state of a long constant input x
    z2 = (b2 - a2) * x;
    z1 = (b1 - a1) * x + z2;
  }
  double operator()(double x) {
    const double y = b0 * x + z1;
    z1 = b1 * x - a1 * y + z2;
    z2 = b2 * x - a2 * y;
    return y;
  }
};

// First-order Gauss-Markov process of variance sigma^2 and correlation time tau, advanced in
// exact discrete steps of dt.
struct Markov {
  double phi = 0, drive = 0, x = 0;
  std::size_t every = 1;  // advance once every `every` output samples (tau >> dt)
};

inline double smoothstep(double x) { return x <= 0 ? 0 : x >= 1 ? 1 : x * x * (3 - 2 * x); }

inline double interpolate(const std::vector<std::pair<double, double>>& table, double u) {
  if (u <= table.front().first) return table.front().second;
  if (u >= table.back().first) return table.back().second;
  auto it = std::upper_bound(table.begin(), table.end(), u, [](double v, const auto& p) { return v < p.first; });
  const auto& hi = *it;
  const auto& lo = *(it - 1);
  return lo.second + (hi.second - lo.second) * (u - lo.first) / (hi.first - lo.first);
}

inline double respond(const AxisResponse& a, double full_scale, double u, double band_wander) {
  const double mag = std::abs(u);
  double gain = 1.0;
  if (a.threshold_dps > 0 || a.threshold_band_dps > 0) {
    if (mag <= a.threshold_dps) return 0.0;
    if (mag < a.threshold_dps + a.threshold_band_dps) {
      const double s = smoothstep((mag - a.threshold_dps) / a.threshold_band_dps);
      gain = std::max(0.0, s + a.band_gain_sd * band_wander * 4.0 * s * (1.0 - s));
    }
  }
  if (!a.scale_table.empty()) gain *= interpolate(a.scale_table, u);
  const double r = u / full_scale;
  gain *= 1.0 + a.nonlinearity_quadratic * std::abs(r) + a.nonlinearity_cubic * r * r;
  gain *= u > 0 ? 1.0 + 0.5 * a.asymmetry : 1.0 - 0.5 * a.asymmetry;
  return gain * u;
}

// The gyro's noise sources, each on its own random stream: white rate noise (per internal
// sample), the blind-zone onset band's gain wander, the bias instability and the rate random
// walk (per output sample).
class NoiseSources {
 public:
  NoiseSources(const GyroSpec& g, std::uint64_t seed)
      : white_(seed, Stream::sim_white),
        band_rng_(seed, Stream::sim_band),
        flicker_rng_(seed, Stream::sim_flicker),
        walk_rng_(seed, Stream::sim_walk) {
    const double dt_out = 1.0 / g.sample_rate_hz;
    // IEEE Std 952's angle random walk N: a tau-average of the rate has 1 sigma N / sqrt(tau) (and
    // so does the Allan deviation), i.e. the two-sided rate spectrum is N^2.
    white_sd_ = g.noise_density_dps_rthz * std::sqrt(g.internal_rate_hz);
    // Low-rate gain wander, one Gauss-Markov process of unit variance per axis.
    for (std::size_t i = 0; i < 3; ++i) {
      const double tau = g.axis[i].band_corr_s;
      band_[i].phi = std::exp(-dt_out / tau);
      band_[i].drive = std::sqrt(1 - band_[i].phi * band_[i].phi);
      band_[i].x = band_rng_.normal();
    }
    // Bias instability: a flicker (1/f) floor approximated by Gauss-Markov processes, two per
    // decade of correlation time. A process of variance q and correlation time tau has the
    // two-sided spectrum 2 q tau / (1 + (2 pi f tau)^2); d of them per decade sum to about
    // d q / (2 f ln 10) inside the band. IEEE Std 952's flicker spectrum is B^2 / (2 pi f), two-sided
    // like its white-noise N^2 (so that the Allan deviation's floor is sqrt(2 ln 2 / pi) B), so
    // q = B^2 ln 10 / (pi d).
    if (g.bias_instability_dps.maxCoeff() > 0) {
      const double per_decade = 2.0;
      const Eigen::Vector3d q = g.bias_instability_dps.cwiseAbs2() * (std::log(10.0) / (kPi * per_decade));
      const double decades = std::log10(g.bias_instability_max_corr_s / g.bias_instability_min_corr_s);
      const int n = std::max(1, static_cast<int>(std::lround(decades * per_decade)) + 1);
      const double fs = g.sample_rate_hz;
      for (int j = 0; j < n; ++j) {
        const double tau = g.bias_instability_min_corr_s * std::pow(10.0, j / per_decade);
        std::array<Markov, 3> p{};
        for (std::size_t i = 0; i < 3; ++i) {
          Markov& mk = p[i];
          const double qi = q[static_cast<Eigen::Index>(i)];
          // Advance slow processes less often: exact for any step, cheaper, smooth enough at tau/100.
          mk.every = std::max<std::size_t>(1, static_cast<std::size_t>(tau / 100.0 * fs));
          const double step = static_cast<double>(mk.every) * dt_out;
          mk.phi = std::exp(-step / tau);
          mk.drive = std::sqrt(qi * (1 - mk.phi * mk.phi));
          mk.x = std::sqrt(qi) * flicker_rng_.normal();
        }
        flicker_.push_back(p);
      }
    }
    walk_sd_ = g.rate_random_walk_dps_rts * std::sqrt(dt_out);
  }

  // Advances the slow terms to output sample `out`; returns the bias drift (flicker + walk).
  Eigen::Vector3d advance_slow(std::size_t out) {
    for (std::size_t i = 0; i < 3; ++i) band_[i].x = band_[i].phi * band_[i].x + band_[i].drive * band_rng_.normal();
    Eigen::Vector3d fl = Eigen::Vector3d::Zero();
    for (auto& p : flicker_)
      for (std::size_t i = 0; i < 3; ++i) {
        if (out % p[i].every == 0) p[i].x = p[i].phi * p[i].x + p[i].drive * flicker_rng_.normal();
        fl[static_cast<long>(i)] += p[i].x;
      }
    if (walk_sd_ > 0 && out > 0)
      for (int i = 0; i < 3; ++i) walk_[i] += walk_sd_ * walk_rng_.normal();
    return fl + walk_;
  }
  double band(int axis) const { return band_[static_cast<std::size_t>(axis)].x; }
  // Adds one internal sample of white noise to y.
  void add_white(Eigen::Vector3d& y) {
    if (white_sd_.maxCoeff() > 0)
      for (int i = 0; i < 3; ++i) y[i] += white_sd_[i] * white_.normal();
  }

 private:
  Rng white_, band_rng_, flicker_rng_, walk_rng_;
  Eigen::Vector3d white_sd_ = Eigen::Vector3d::Zero();
  double walk_sd_ = 0;
  std::array<Markov, 3> band_{};
  std::vector<std::array<Markov, 3>> flicker_;
  Eigen::Vector3d walk_ = Eigen::Vector3d::Zero();
};

// What the chip reports for an internal value: clamped to full scale, quantised to its step,
// and printed to a millionth of a deg/s (never as -0).
inline double output_sample(double y, double full_scale_dps, double q_step) {
  double value = std::clamp(y, -full_scale_dps, full_scale_dps);
  if (q_step > 0) value = std::round(value / q_step) * q_step;
  value = std::round(value * 1e6) / 1e6;
  return value == 0.0 ? 0.0 : value;
}

// The die's temperature s after power-on (GyroSpec's warm-up).
inline double die_temp_c(const GyroSpec& g, double s) {
  return g.temp_start_c + g.temp_rise_c * (1.0 - std::exp(-s / g.temp_time_constant_s));
}
// The MEMS element's, s after power-on with the die at die_c: the die's through a first-order
// lag of g.mems_lag_s (die_c itself without one), both at start_c at power-on. For the warm-up's
// exponential (time constant a) through a lag b the response is exact:
// rise (1 - (a e^(-s/a) - b e^(-s/b)) / (a - b)), and (1 - (1 + s/a) e^(-s/a)) when a = b.
inline double mems_temp_c(const GyroSpec& g, double s, double die_c) {
  const double a = g.temp_time_constant_s, b = g.mems_lag_s;
  if (!(b > 0)) return die_c;
  const double fraction = std::abs(a - b) < 1e-9 * a ? 1.0 - (1.0 + s / a) * std::exp(-s / a)
                                                     : 1.0 - (a * std::exp(-s / a) - b * std::exp(-s / b)) / (a - b);
  return g.temp_start_c + g.temp_rise_c * fraction;
}
// What the temperature sensor reports for a die temperature: its offset added, in its steps.
inline double reported_temp_c(const GyroSpec& g, double die_c) {
  const double t = die_c + g.temp_sensor_offset_c;
  return g.temp_sensor_lsb_per_c > 0 ? std::round(t * g.temp_sensor_lsb_per_c) / g.temp_sensor_lsb_per_c : t;
}

// One gyro, three axes, stepped at the internal rate: begin_output() at the first internal
// sample of every output sample, then internal() for each internal sample.
//
// In a chamber (a plan with an ambient schedule) the board follows the air through a first-order
// lag of temp_time_constant_s, the die is the board plus its self-heating rise, and the MEMS
// element follows the die through mems_lag_s. Both lags are states stepped at the output rate
// (exactly, for an input held over the step), from the chamber's first temperature at power-on:
// the board has soaked there and the warm-up holds it.
class GyroChain {
 public:
  GyroChain(const GyroSpec& g, std::uint64_t seed, double warmup_s, const RatePlan* chamber = nullptr)
      : g_(g),
        noise_(g, seed),
        warmup_s_(warmup_s),
        q_step_(g.lsb_per_dps > 0 ? 1.0 / g.lsb_per_dps : 0.0),
        chamber_(chamber != nullptr && !chamber->ambient.empty() ? chamber : nullptr) {
    if (g.lowpass_hz > 0)
      for (auto& f : lpf_) f = Biquad(g.lowpass_hz, g.internal_rate_hz);
    if (chamber_ != nullptr) {
      board_c_ = mems_board_c_ = chamber_->ambient_c(0.0);
      const double dt = 1.0 / g.sample_rate_hz;
      board_step_ = -std::expm1(-dt / g.temp_time_constant_s);
      mems_step_ = g.mems_lag_s > 0 ? -std::expm1(-dt / g.mems_lag_s) : 1.0;
    }
  }
  // Slow terms (drift, temperature) advance at the output rate, one output sample after another.
  void begin_output(std::size_t out) {
    const double t_out = static_cast<double>(out) / g_.sample_rate_hz;
    const Eigen::Vector3d drift = noise_.advance_slow(out);
    double die_c = die_temp_c(g_, t_out + warmup_s_);
    double mems_c = mems_temp_c(g_, t_out + warmup_s_, die_c);
    if (chamber_ != nullptr) {
      // The self-heating parts above are relative to start_c; the chamber moves the board under them.
      board_c_ += board_step_ * (chamber_->ambient_c(t_out) - board_c_);
      mems_board_c_ += mems_step_ * (board_c_ - mems_board_c_);
      die_c += board_c_ - g_.temp_start_c;
      mems_c += mems_board_c_ - g_.temp_start_c;
    }
    const double delta_temp_c = mems_c - g_.temp_start_c;
    bias_slow_ = g_.bias_dps + g_.bias_tempco_dps_per_c * delta_temp_c + drift;
    if (!g_.bias_curve_dps.isZero()) bias_slow_ += g_.bias_curve_dps * std::expm1(delta_temp_c / g_.bias_curve_width_c);
    scale_temp_ = Eigen::Vector3d::Ones() + g_.scale_tempco_ppm_per_c * (1e-6 * delta_temp_c);
    temp_c_ = reported_temp_c(g_, die_c);
  }
  // One internal sample: u is the sensor-frame input rate, extra_dps is added to the output
  // before the noise and the filter (g-sensitivity); returns the filtered output, deg/s.
  Eigen::Vector3d internal(const Eigen::Vector3d& u, const Eigen::Vector3d& extra_dps = Eigen::Vector3d::Zero()) {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i)
      v[i] = respond(g_.axis[static_cast<std::size_t>(i)], g_.full_scale_dps, u[i], noise_.band(i));
    Eigen::Vector3d y = bias_slow_ + scale_temp_.cwiseProduct(g_.scale_misalignment * v) + extra_dps;
    if (first_ && g_.lowpass_hz > 0) {
      for (int i = 0; i < 3; ++i) lpf_[static_cast<std::size_t>(i)].settle(y[i]);  // warmed up: no start transient
      first_ = false;
    }
    noise_.add_white(y);
    for (int i = 0; i < 3; ++i) y[i] = g_.lowpass_hz > 0 ? lpf_[static_cast<std::size_t>(i)](y[i]) : y[i];
    return y;
  }
  // What the chip reports for a filtered value.
  double output(double y) const { return output_sample(y, g_.full_scale_dps, q_step_); }
  double temp_c() const { return temp_c_; }  // as the temperature sensor reports it

 private:
  const GyroSpec& g_;
  NoiseSources noise_;
  double warmup_s_;
  double q_step_;
  const RatePlan* chamber_;
  double board_c_ = 0, mems_board_c_ = 0;  // the chamber's part of the board's and the MEMS element's temperatures
  double board_step_ = 0, mems_step_ = 0;
  std::array<Biquad, 3> lpf_{};
  Eigen::Vector3d bias_slow_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale_temp_ = Eigen::Vector3d::Ones();
  double temp_c_ = 0;
  bool first_ = true;
};

}  // namespace gyrocal::sim_internal
