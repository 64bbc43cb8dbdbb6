// The simulator: a rate plan run on a three-axis rate table carrying a MEMS gyro.
//
// The table executes the plan step by step (ramp at the plan's acceleration, hold, ramp back,
// rest) with its rate error and jitter; the frames' angles are integrated so that the Earth's
// rate and the rotation axes are projected correctly whatever the table's attitude. The gyro
// follows the signal chain in device.hpp at its internal rate and is sampled at its output rate.
// The log has t, gx, gy, gz (deg/s, quantised to the chip's step and written to 1e-6 deg/s),
// wx, wy, wz (the table's commanded frame rates, deg/s) and temp (deg C).
//
// Reproducible: the same plan, device and seed give the same log, bit for bit.
#pragma once

#include <cstdint>
#include <functional>

#include "gyrocal/log/log.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/sim/device.hpp"

namespace gyrocal {

struct SimOptions {
  explicit SimOptions(std::uint64_t seed_value = 1) : seed(seed_value) {}
  std::uint64_t seed = 1;
  std::function<void(double fraction_done)> progress;  // called about every 1 %
  // When set, the log is handed over in blocks of block_rows rows (the last one shorter) and
  // simulate() returns an empty log: memory stays constant however long the plan.
  std::function<void(const RateLog& block)> sink;
  std::size_t block_rows = 1 << 16;
  void validate() const;  // a usage Error for blocks of no rows
};

RateLog simulate(const RatePlan& plan, const DeviceProfile& device, const SimOptions& options = SimOptions());

// Samples the plan's duration gives at the device's output rate.
std::size_t simulated_rows(const RatePlan& plan, const DeviceProfile& device);

}  // namespace gyrocal
