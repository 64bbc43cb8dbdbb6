// Shared helpers of gyrocal's tests.
#pragma once

#include <filesystem>
#include <fstream>
#include <functional>
#include <gtest/gtest.h>
#include <initializer_list>
#include <string>

#include "gyrocal/core/error.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/device.hpp"
#include "gyrocal/sim/sim.hpp"

namespace gyrocal::test {

inline std::string source_dir() { return GYROCAL_SOURCE_DIR; }

// A fresh folder for one test's files.
inline std::filesystem::path temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("gyrocal-test-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// Runs fn, expects a gyrocal::Error whose message contains every one of the parts.
inline void expect_error(const std::function<void()>& fn,
                         std::initializer_list<std::string> parts,
                         ErrorKind kind = ErrorKind::data) {
  try {
    fn();
    ADD_FAILURE() << "expected gyrocal::Error";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const std::string& p : parts)
      EXPECT_NE(what.find(p), std::string::npos) << "message: " << what << "\nmissing: " << p;
    EXPECT_EQ(e.kind(), kind) << what;
  }
}

// A gyro with white noise, quantisation and the DLPF only: no nonlinearity, drift or Earth rate,
// so a linear model describes it exactly up to the noise.
inline DeviceProfile clean_device() {
  DeviceProfile d = load_device("mpu6050");
  d.name = "clean";
  for (auto& a : d.gyro.axis) a = AxisResponse{};
  d.gyro.bias_instability_dps = 0;
  d.gyro.rate_random_walk_dps_rts = 0;
  d.gyro.temp_rise_c = 0;
  d.gyro.bias_tempco_dps_per_c.setZero();
  d.gyro.scale_tempco_ppm_per_c.setZero();
  d.table.rate_error_ppm = 0;
  d.table.rate_noise_dps = 0;
  d.table.earth_rate_dph = 0;
  return d;
}

// Plateau means of an R5 calibration (0 and +-m for m from 1 to max_dps, 30 s holds, three
// frames) simulated on device d with seed and segmented with the plan.
inline PlateauTable simulated_means(const DeviceProfile& d, double max_dps, std::uint64_t seed) {
  SeriesPlanOptions po;
  po.max_dps = max_dps;
  po.timing.hold_s = 30;
  const RatePlan plan = make_series_plan(po);
  return segment(simulate(plan, d, SimOptions(seed)), &plan).table;
}

}  // namespace gyrocal::test
