#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/sim/sim.hpp"

namespace gyrocal {

namespace {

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

double smoothstep(double x) { return x <= 0 ? 0 : x >= 1 ? 1 : x * x * (3 - 2 * x); }

double interpolate(const std::vector<std::pair<double, double>>& table, double u) {
  if (u <= table.front().first) return table.front().second;
  if (u >= table.back().first) return table.back().second;
  auto it = std::upper_bound(table.begin(), table.end(), u, [](double v, const auto& p) { return v < p.first; });
  const auto& hi = *it;
  const auto& lo = *(it - 1);
  return lo.second + (hi.second - lo.second) * (u - lo.first) / (hi.first - lo.first);
}

double respond(const AxisResponse& a, double full_scale, double u, double band_wander) {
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

}  // namespace

std::size_t simulated_rows(const RatePlan& plan, const DeviceProfile& device) {
  const double rows = std::floor(plan.duration_s() * device.gyro.sample_rate_hz + 1e-9);
  if (!(rows >= 0 && rows <= 1e13))  // 1e13 rows: some 400 TB of log
    throw Error(fmt::format("the plan lasts {:.4g} s: at {:g} Hz that is more samples than a log can hold",
                            plan.duration_s(), device.gyro.sample_rate_hz));
  return static_cast<std::size_t>(rows);
}

namespace {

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
    if (g.bias_instability_dps > 0) {
      const double per_decade = 2.0;
      const double q = g.bias_instability_dps * g.bias_instability_dps * std::log(10.0) / (kPi * per_decade);
      const double decades = std::log10(g.bias_instability_max_corr_s / g.bias_instability_min_corr_s);
      const int n = std::max(1, static_cast<int>(std::lround(decades * per_decade)) + 1);
      const double fs = g.sample_rate_hz;
      for (int j = 0; j < n; ++j) {
        const double tau = g.bias_instability_min_corr_s * std::pow(10.0, j / per_decade);
        std::array<Markov, 3> p{};
        for (auto& mk : p) {
          // Advance slow processes less often: exact for any step, cheaper, smooth enough at tau/100.
          mk.every = std::max<std::size_t>(1, static_cast<std::size_t>(tau / 100.0 * fs));
          const double step = static_cast<double>(mk.every) * dt_out;
          mk.phi = std::exp(-step / tau);
          mk.drive = std::sqrt(q * (1 - mk.phi * mk.phi));
          mk.x = std::sqrt(q) * flicker_rng_.normal();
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
    if (white_sd_ > 0)
      for (int i = 0; i < 3; ++i) y[i] += white_sd_ * white_.normal();
  }

 private:
  Rng white_, band_rng_, flicker_rng_, walk_rng_;
  double white_sd_ = 0, walk_sd_ = 0;
  std::array<Markov, 3> band_{};
  std::vector<std::array<Markov, 3>> flicker_;
  Eigen::Vector3d walk_ = Eigen::Vector3d::Zero();
};

// The three frames' angles, and what they do to the sensor: which sensor direction the moving
// frame turns about, and where the Earth's rate points.
class TableAttitude {
 public:
  explicit TableAttitude(const DeviceProfile& device) : R_mount_(device.mount_rotation()) {
    const TableSpec& tb = device.table;
    // Earth rate in the table's base frame: x up (outer axis), y east, z north.
    const double lat = tb.latitude_deg * kDegToRad;
    earth_base_ = tb.earth_rate_dph / kDphPerDps * Eigen::Vector3d(std::sin(lat), 0.0, std::cos(lat));
    has_earth_ = tb.earth_rate_dph > 0;
  }
  void turn(Frame f, double rate_dps, double dt_s) { angle_deg_[static_cast<std::size_t>(f)] += rate_dps * dt_s; }
  // Axis of the moving frame in the body (inner-frame) coordinates.
  Eigen::Vector3d moving_axis(Frame f) const {
    const Eigen::Matrix3d Ri =
        Eigen::AngleAxisd(angle_deg_[2] * kDegToRad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Matrix3d Rm =
        Eigen::AngleAxisd(angle_deg_[1] * kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
    switch (f) {
      case Frame::outer:
        return Ri.transpose() * Rm.transpose() * Eigen::Vector3d::UnitX();
      case Frame::middle:
        return Ri.transpose() * Eigen::Vector3d::UnitY();
      case Frame::inner:
        return Eigen::Vector3d::UnitZ();
    }
    return Eigen::Vector3d::UnitX();
  }
  // The Earth's rate on the sensor axes at the current angles (zero without it).
  Eigen::Vector3d earth_in_sensor() const {
    return has_earth_ ? Eigen::Vector3d(R_mount_ * base_to_body() * earth_base_) : Eigen::Vector3d::Zero();
  }
  bool has_earth() const { return has_earth_; }
  const Eigen::Matrix3d& R_mount() const { return R_mount_; }

 private:
  Eigen::Matrix3d base_to_body() const {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(angle_deg_[0] * kDegToRad, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(angle_deg_[1] * kDegToRad, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(angle_deg_[2] * kDegToRad, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    return R.transpose();
  }
  Eigen::Matrix3d R_mount_;
  Eigen::Vector3d earth_base_;
  bool has_earth_ = false;
  std::array<double, 3> angle_deg_ = {0, 0, 0};  // outer, middle, inner frame angles
};

// What the chip reports for an internal value: clamped to full scale, quantised to its step,
// and printed to a millionth of a deg/s (never as -0).
double output_sample(double y, double full_scale_dps, double q_step) {
  double value = std::clamp(y, -full_scale_dps, full_scale_dps);
  if (q_step > 0) value = std::round(value / q_step) * q_step;
  value = std::round(value * 1e6) / 1e6;
  return value == 0.0 ? 0.0 : value;
}

// The log being filled: all of it in memory, or blocks of capacity rows handed to the sink.
class BlockSink {
 public:
  BlockSink(const SimOptions& options, std::size_t rows) : options_(options), rows_(rows) {
    capacity_ = options.sink ? std::min(std::max<std::size_t>(options.block_rows, 1), rows) : rows;
    log_.source = "simulation";
    for (const char* name : {"t", "gx", "gy", "gz", "wx", "wy", "wz", "temp"}) {
      log_.add_column(name);
      log_.columns.back().resize(capacity_);
    }
  }
  // Row of output sample `out` in the current block.
  std::size_t row(std::size_t out) const { return out - base_; }
  double* column(std::size_t c) { return log_.columns[c].data(); }
  // After output sample `out` is written: hands a full (or the last) block to the sink.
  void written(std::size_t out) {
    const std::size_t r = out - base_;
    if (options_.sink && (r + 1 == capacity_ || out + 1 == rows_)) {
      for (auto& c : log_.columns) c.resize(r + 1);
      options_.sink(log_);
      for (auto& c : log_.columns) c.resize(capacity_);
      base_ = out + 1;
    }
  }
  RateLog finish() {
    if (options_.sink)
      for (auto& c : log_.columns) c.clear();
    return std::move(log_);
  }

 private:
  const SimOptions& options_;
  std::size_t rows_, capacity_ = 0;
  std::size_t base_ = 0;  // output row of the block's first row
  RateLog log_;
};

}  // namespace

RateLog simulate(const RatePlan& plan, const DeviceProfile& device, const SimOptions& options) {
  const GyroSpec& g = device.gyro;
  const TableSpec& tb = device.table;
  if (plan.steps.empty()) throw_usage("the plan has no steps");
  if (plan.accel_dps2 > tb.max_accel_dps2 * (1 + 1e-12))
    throw Error(
        fmt::format("{}: \"accel_dps2\": the plan asks for {:g} deg/s^2 but the table of device '{}' reaches at "
                    "most {:g} deg/s^2",
                    plan.source.empty() ? "the plan" : plan.source, plan.accel_dps2, device.name, tb.max_accel_dps2));

  const double fs = g.sample_rate_hz;
  const std::size_t per_output = static_cast<std::size_t>(std::llround(g.internal_rate_hz / fs));  // internal samples
  const double dt = 1.0 / g.internal_rate_hz, dt_out = 1.0 / fs;
  const std::size_t rows = simulated_rows(plan, device);
  const std::vector<PlanPhase> phases = plan_timeline(plan);  // log time starts after the warm-up

  BlockSink sink(options, rows);
  double* const col_t = sink.column(0);
  const std::array<double*, 3> col_g = {sink.column(1), sink.column(2), sink.column(3)};
  const std::array<double*, 3> col_w = {sink.column(4), sink.column(5), sink.column(6)};
  double* const col_temp = sink.column(7);

  NoiseSources noise(g, options.seed);
  Rng table_rng(options.seed, Stream::sim_table);
  TableAttitude table(device);
  const Eigen::Matrix3d& S = g.scale_misalignment;
  std::array<Biquad, 3> lpf{};
  if (g.lowpass_hz > 0)
    for (auto& f : lpf) f = Biquad(g.lowpass_hz, g.internal_rate_hz);

  const double rate_gain = 1.0 + tb.rate_error_ppm * 1e-6;
  const double q_step = g.lsb_per_dps > 0 ? 1.0 / g.lsb_per_dps : 0.0;
  std::size_t phase = 0;
  std::size_t current_step = static_cast<std::size_t>(-1);
  Frame frame = plan.steps[0].frame;
  Eigen::Vector3d axis_body = table.moving_axis(frame);
  Eigen::Vector3d earth_sensor = table.earth_in_sensor();
  Eigen::Vector3d bias_slow = Eigen::Vector3d::Zero();
  double temp_c = g.temp_start_c;
  Eigen::Vector3d scale_temp = Eigen::Vector3d::Ones();
  bool first = true;

  const std::size_t total = rows * per_output;
  const std::size_t report_every = std::max<std::size_t>(1, rows / 100);
  for (std::size_t j = 0; j < total; ++j) {
    // The table: the commanded rate of the phase, the frame it turns.
    const double tj = static_cast<double>(j) * dt;
    while (phase + 1 < phases.size() && tj >= phases[phase].end_s) ++phase;
    if (phases[phase].step != current_step) {
      current_step = phases[phase].step;
      frame = plan.steps[current_step].frame;
      axis_body = table.moving_axis(frame);
    }
    const PlanPhase& ph = phases[phase];
    double commanded = ph.start_dps + ph.slope_dps2 * (tj - ph.start_s);
    if (ph.slope_dps2 != 0) {
      // Keep the ramp within its end values against rounding at the phase boundaries.
      const double r = plan.steps[current_step].rate_dps;
      if (ph.start_dps == 0.0) {
        if (std::abs(commanded) > std::abs(r)) commanded = r;
      } else if (commanded * ph.start_dps < 0) {
        commanded = 0.0;
      }
    }
    double actual = commanded * rate_gain;
    if (tb.rate_noise_dps > 0 && commanded != 0.0) actual += tb.rate_noise_dps * table_rng.normal();
    table.turn(frame, actual, dt);

    const std::size_t out = j / per_output;
    const bool sample_now = j % per_output == 0;
    if (sample_now) {
      // Slow terms advance at the output rate.
      const double t_out = static_cast<double>(out) * dt_out;
      const Eigen::Vector3d drift = noise.advance_slow(out);
      temp_c = g.temp_start_c + g.temp_rise_c * (1.0 - std::exp(-(t_out + plan.warmup_s) / g.temp_time_constant_s));
      const double delta_temp_c = temp_c - g.temp_start_c;
      bias_slow = g.bias_dps + g.bias_tempco_dps_per_c * delta_temp_c + drift;
      scale_temp = Eigen::Vector3d::Ones() + g.scale_tempco_ppm_per_c * (1e-6 * delta_temp_c);
      if (table.has_earth()) earth_sensor = table.earth_in_sensor();
    }

    // The gyro: response per axis, scale and misalignment, bias, white noise, the low-pass filter.
    const Eigen::Vector3d u = table.R_mount() * (axis_body * actual) + earth_sensor;
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i)
      v[i] = respond(g.axis[static_cast<std::size_t>(i)], g.full_scale_dps, u[i], noise.band(i));
    Eigen::Vector3d y = bias_slow + scale_temp.cwiseProduct(S * v);
    if (first && g.lowpass_hz > 0) {
      for (int i = 0; i < 3; ++i) lpf[static_cast<std::size_t>(i)].settle(y[i]);  // warmed up: no start transient
      first = false;
    }
    noise.add_white(y);
    for (int i = 0; i < 3; ++i) y[i] = g.lowpass_hz > 0 ? lpf[static_cast<std::size_t>(i)](y[i]) : y[i];

    if (sample_now) {
      const std::size_t r = sink.row(out);
      col_t[r] = static_cast<double>(out) / fs;
      for (std::size_t i = 0; i < 3; ++i) {
        col_g[i][r] = output_sample(y[static_cast<Eigen::Index>(i)], g.full_scale_dps, q_step);
        col_w[i][r] = 0.0;
      }
      const double w = std::round(commanded * 1e6) / 1e6;
      col_w[static_cast<std::size_t>(frame)][r] = w == 0.0 ? 0.0 : w;
      col_temp[r] = std::round(temp_c * 1e4) / 1e4;
      if (options.progress && out % report_every == 0)
        options.progress(static_cast<double>(out) / static_cast<double>(rows));
      sink.written(out);
    }
  }
  if (options.progress) options.progress(1.0);
  return sink.finish();
}

}  // namespace gyrocal
