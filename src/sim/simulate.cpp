#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/sim/sim.hpp"

#include "gyro_chain.hpp"

namespace gyrocal {

std::size_t simulated_rows(const RatePlan& plan, const DeviceProfile& device) {
  const double rows = std::floor(plan.duration_s() * device.gyro.sample_rate_hz + 1e-9);
  if (!(rows >= 0 && rows <= 1e13))  // 1e13 rows: some 400 TB of log
    throw Error(fmt::format("the plan lasts {:.4g} s: at {:g} Hz that is more samples than a log can hold",
                            plan.duration_s(), device.gyro.sample_rate_hz));
  return static_cast<std::size_t>(rows);
}

namespace {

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

void SimOptions::validate() const {
  if (block_rows < 1) throw_usage("the simulation's blocks must hold 1 row or more");
}

RateLog simulate(const RatePlan& plan, const DeviceProfile& device, const SimOptions& options) {
  options.validate();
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
  const double dt = 1.0 / g.internal_rate_hz;
  const std::size_t rows = simulated_rows(plan, device);
  const std::vector<PlanPhase> phases = plan_timeline(plan);  // log time starts after the warm-up

  BlockSink sink(options, rows);
  double* const col_t = sink.column(0);
  const std::array<double*, 3> col_g = {sink.column(1), sink.column(2), sink.column(3)};
  const std::array<double*, 3> col_w = {sink.column(4), sink.column(5), sink.column(6)};
  double* const col_temp = sink.column(7);

  sim_internal::GyroChain gyro(g, options.seed, plan.warmup_s, &plan);
  Rng table_rng(options.seed, Stream::sim_table);
  TableAttitude table(device);

  const double rate_gain = 1.0 + tb.rate_error_ppm * 1e-6;
  std::size_t phase = 0;
  std::size_t current_step = static_cast<std::size_t>(-1);
  Frame frame = plan.steps[0].frame;
  Eigen::Vector3d axis_body = table.moving_axis(frame);
  Eigen::Vector3d earth_sensor = table.earth_in_sensor();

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
      gyro.begin_output(out);
      if (table.has_earth()) earth_sensor = table.earth_in_sensor();
    }

    // The gyro: response per axis, scale and misalignment, bias, white noise, the low-pass filter.
    const Eigen::Vector3d u = table.R_mount() * (axis_body * actual) + earth_sensor;
    const Eigen::Vector3d y = gyro.internal(u);

    if (sample_now) {
      const std::size_t r = sink.row(out);
      col_t[r] = static_cast<double>(out) / fs;
      for (std::size_t i = 0; i < 3; ++i) {
        col_g[i][r] = gyro.output(y[static_cast<Eigen::Index>(i)]);
        col_w[i][r] = 0.0;
      }
      const double w = std::round(commanded * 1e6) / 1e6;
      col_w[static_cast<std::size_t>(frame)][r] = w == 0.0 ? 0.0 : w;
      col_temp[r] = std::round(gyro.temp_c() * 1e4) / 1e4;
      if (options.progress && out % report_every == 0)
        options.progress(static_cast<double>(out) / static_cast<double>(rows));
      sink.written(out);
    }
  }
  if (options.progress) options.progress(1.0);
  return sink.finish();
}

}  // namespace gyrocal
