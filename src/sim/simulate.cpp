#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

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
  return static_cast<std::size_t>(std::floor(plan.duration_s() * device.gyro.sample_rate_hz + 1e-9));
}

RateLog simulate(const RatePlan& plan, const DeviceProfile& device, const SimOptions& options) {
  const GyroSpec& g = device.gyro;
  const TableSpec& tb = device.table;
  if (plan.steps.empty()) throw_usage("the plan has no steps");
  if (plan.accel_dps2 > tb.max_accel_dps2 * (1 + 1e-12))
    throw Error("the plan asks for " + std::to_string(plan.accel_dps2) + " deg/s^2 but the table '" + device.name +
                "' reaches at most " + std::to_string(tb.max_accel_dps2) + " deg/s^2");

  const double fs = g.sample_rate_hz;
  const std::size_t m = static_cast<std::size_t>(std::llround(g.internal_rate_hz / fs));
  const double dt = 1.0 / g.internal_rate_hz;
  const std::size_t rows = simulated_rows(plan, device);

  // The table's timeline: per step, ramp up, hold, ramp down, rest (log time starts after warm-up).
  const std::vector<PlanPhase> phases = plan_timeline(plan);

  RateLog log;
  log.source = "simulation";
  const std::size_t capacity = options.sink ? std::min(std::max<std::size_t>(options.block_rows, 1), rows) : rows;
  for (const char* name : {"t", "gx", "gy", "gz", "wx", "wy", "wz", "temp"}) {
    log.add_column(name);
    log.columns.back().resize(capacity);
  }
  std::size_t base = 0;  // output row of the block's first row
  auto& col_t = log.columns[0];
  std::array<double*, 3> col_g = {log.columns[1].data(), log.columns[2].data(), log.columns[3].data()};
  std::array<double*, 3> col_w = {log.columns[4].data(), log.columns[5].data(), log.columns[6].data()};
  double* col_temp = log.columns[7].data();

  Rng white(options.seed, Stream::sim_white), band_rng(options.seed, Stream::sim_band),
      flicker_rng(options.seed, Stream::sim_flicker), walk_rng(options.seed, Stream::sim_walk),
      table_rng(options.seed, Stream::sim_table);

  const Eigen::Matrix3d R_mount = device.mount_rotation();
  const Eigen::Matrix3d& S = g.scale_misalignment;
  // IEEE Std 952's angle random walk N: a tau-average of the rate has 1 sigma N / sqrt(tau) (and
  // so does the Allan deviation), i.e. the two-sided rate spectrum is N^2.
  const double white_sd = g.noise_density_dps_rthz * std::sqrt(g.internal_rate_hz);
  const double dt_out = 1.0 / fs;

  // Low-rate gain wander, one Gauss-Markov process of unit variance per axis.
  std::array<Markov, 3> band{};
  for (std::size_t i = 0; i < 3; ++i) {
    const double tau = g.axis[i].band_corr_s;
    band[i].phi = std::exp(-dt_out / tau);
    band[i].drive = std::sqrt(1 - band[i].phi * band[i].phi);
    band[i].x = band_rng.normal();
  }
  // Bias instability: a flicker (1/f) floor approximated by Gauss-Markov processes, two per
  // decade of correlation time. A process of variance q and correlation time tau has the
  // two-sided spectrum 2 q tau / (1 + (2 pi f tau)^2); d of them per decade sum to about
  // d q / (2 f ln 10) inside the band. IEEE Std 952's flicker spectrum is B^2 / (2 pi f), two-sided
  // like its white-noise N^2 (so that the Allan deviation's floor is sqrt(2 ln 2 / pi) B), so
  // q = B^2 ln 10 / (pi d).
  std::vector<std::array<Markov, 3>> flicker;
  if (g.bias_instability_dps > 0) {
    const double per_decade = 2.0;
    const double q = g.bias_instability_dps * g.bias_instability_dps * std::log(10.0) / (kPi * per_decade);
    const double decades = std::log10(g.bias_instability_max_corr_s / g.bias_instability_min_corr_s);
    const int n = std::max(1, static_cast<int>(std::lround(decades * per_decade)) + 1);
    for (int j = 0; j < n; ++j) {
      const double tau = g.bias_instability_min_corr_s * std::pow(10.0, j / per_decade);
      std::array<Markov, 3> p{};
      for (auto& mk : p) {
        // Advance slow processes less often: exact for any step, cheaper, smooth enough at tau/100.
        mk.every = std::max<std::size_t>(1, static_cast<std::size_t>(tau / 100.0 * fs));
        const double step = static_cast<double>(mk.every) * dt_out;
        mk.phi = std::exp(-step / tau);
        mk.drive = std::sqrt(q * (1 - mk.phi * mk.phi));
        mk.x = std::sqrt(q) * flicker_rng.normal();
      }
      flicker.push_back(p);
    }
  }
  Eigen::Vector3d walk = Eigen::Vector3d::Zero();
  const double walk_sd = g.rate_random_walk_dps_rts * std::sqrt(dt_out);

  std::array<Biquad, 3> lpf{};
  if (g.lowpass_hz > 0)
    for (auto& f : lpf) f = Biquad(g.lowpass_hz, g.internal_rate_hz);

  // Earth rate in the table's base frame: x up (outer axis), y east, z north.
  const double lat = tb.latitude_deg * kDegToRad;
  const Eigen::Vector3d earth_base =
      tb.earth_rate_dph / kDphPerDps * Eigen::Vector3d(std::sin(lat), 0.0, std::cos(lat));
  const bool has_earth = tb.earth_rate_dph > 0;
  std::array<double, 3> angle_deg = {0, 0, 0};  // outer, middle, inner frame angles
  auto base_to_body = [&]() -> Eigen::Matrix3d {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(angle_deg[0] * kDegToRad, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(angle_deg[1] * kDegToRad, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(angle_deg[2] * kDegToRad, Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    return R.transpose();
  };
  // Axis of the moving frame in the body (inner-frame) coordinates.
  auto moving_axis = [&](Frame f) -> Eigen::Vector3d {
    const Eigen::Matrix3d Ri = Eigen::AngleAxisd(angle_deg[2] * kDegToRad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Matrix3d Rm = Eigen::AngleAxisd(angle_deg[1] * kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
    switch (f) {
      case Frame::outer:
        return Ri.transpose() * Rm.transpose() * Eigen::Vector3d::UnitX();
      case Frame::middle:
        return Ri.transpose() * Eigen::Vector3d::UnitY();
      case Frame::inner:
        return Eigen::Vector3d::UnitZ();
    }
    return Eigen::Vector3d::UnitX();
  };

  const double rate_gain = 1.0 + tb.rate_error_ppm * 1e-6;
  const double q_step = g.lsb_per_dps > 0 ? 1.0 / g.lsb_per_dps : 0.0;
  std::size_t phase = 0;
  std::size_t current_step = static_cast<std::size_t>(-1);
  Frame frame = plan.steps[0].frame;
  Eigen::Vector3d axis_body = moving_axis(frame);
  Eigen::Vector3d earth_sensor =
      has_earth ? Eigen::Vector3d(R_mount * base_to_body() * earth_base) : Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_slow = Eigen::Vector3d::Zero();
  double temp_c = g.temp_start_c;
  Eigen::Vector3d scale_temp = Eigen::Vector3d::Ones();
  bool first = true;

  const std::size_t total = rows * m;
  const std::size_t report_every = std::max<std::size_t>(1, rows / 100);
  for (std::size_t j = 0; j < total; ++j) {
    const double tj = static_cast<double>(j) * dt;
    while (phase + 1 < phases.size() && tj >= phases[phase].end_s) ++phase;
    if (phases[phase].step != current_step) {
      current_step = phases[phase].step;
      frame = plan.steps[current_step].frame;
      axis_body = moving_axis(frame);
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
    angle_deg[static_cast<std::size_t>(frame)] += actual * dt;

    const std::size_t out = j / m;
    const bool sample_now = j % m == 0;
    if (sample_now) {
      // Slow terms advance at the output rate.
      const double t_out = static_cast<double>(out) * dt_out;
      for (std::size_t i = 0; i < 3; ++i) band[i].x = band[i].phi * band[i].x + band[i].drive * band_rng.normal();
      Eigen::Vector3d fl = Eigen::Vector3d::Zero();
      for (auto& p : flicker)
        for (std::size_t i = 0; i < 3; ++i) {
          if (out % p[i].every == 0) p[i].x = p[i].phi * p[i].x + p[i].drive * flicker_rng.normal();
          fl[static_cast<long>(i)] += p[i].x;
        }
      if (walk_sd > 0 && out > 0)
        for (int i = 0; i < 3; ++i) walk[i] += walk_sd * walk_rng.normal();
      temp_c = g.temp_start_c + g.temp_rise_c * (1.0 - std::exp(-(t_out + plan.warmup_s) / g.temp_time_constant_s));
      const double delta_temp_c = temp_c - g.temp_start_c;
      bias_slow = g.bias_dps + g.bias_tempco_dps_per_c * delta_temp_c + fl + walk;
      scale_temp = Eigen::Vector3d::Ones() + g.scale_tempco_ppm_per_c * (1e-6 * delta_temp_c);
      if (has_earth) earth_sensor = R_mount * base_to_body() * earth_base;
    }

    const Eigen::Vector3d u = R_mount * (axis_body * actual) + earth_sensor;
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i)
      v[i] = respond(g.axis[static_cast<std::size_t>(i)], g.full_scale_dps, u[i], band[static_cast<std::size_t>(i)].x);
    Eigen::Vector3d y = bias_slow + scale_temp.cwiseProduct(S * v);
    if (first && g.lowpass_hz > 0) {
      for (int i = 0; i < 3; ++i) lpf[static_cast<std::size_t>(i)].settle(y[i]);  // warmed up: no start transient
      first = false;
    }
    if (white_sd > 0)
      for (int i = 0; i < 3; ++i) y[i] += white_sd * white.normal();
    for (int i = 0; i < 3; ++i) y[i] = g.lowpass_hz > 0 ? lpf[static_cast<std::size_t>(i)](y[i]) : y[i];

    if (sample_now) {
      const std::size_t r = out - base;
      col_t[r] = static_cast<double>(out) / fs;
      for (int i = 0; i < 3; ++i) {
        double value = std::clamp(y[i], -g.full_scale_dps, g.full_scale_dps);
        if (q_step > 0) value = std::round(value / q_step) * q_step;
        value = std::round(value * 1e6) / 1e6;
        col_g[static_cast<std::size_t>(i)][r] = value == 0.0 ? 0.0 : value;
        col_w[static_cast<std::size_t>(i)][r] = 0.0;
      }
      const double w = std::round(commanded * 1e6) / 1e6;
      col_w[static_cast<std::size_t>(frame)][r] = w == 0.0 ? 0.0 : w;
      col_temp[r] = std::round(temp_c * 1e4) / 1e4;
      if (options.progress && out % report_every == 0)
        options.progress(static_cast<double>(out) / static_cast<double>(rows));
      if (options.sink && (r + 1 == capacity || out + 1 == rows)) {
        for (auto& c : log.columns) c.resize(r + 1);
        options.sink(log);
        for (auto& c : log.columns) c.resize(capacity);
        base = out + 1;
      }
    }
  }
  if (options.progress) options.progress(1.0);
  if (options.sink)
    for (auto& c : log.columns) c.clear();
  return log;
}

}  // namespace gyrocal
