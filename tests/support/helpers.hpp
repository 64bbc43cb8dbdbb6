// Shared helpers of gyrocal's tests.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <functional>
#include <gtest/gtest.h>
#include <initializer_list>
#include <sstream>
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

// |a(i, j) - b(i, j)| <= tolerance(i, j) for every entry; otherwise both matrices, their
// difference and the worst entry, for EXPECT_TRUE(test::matrix_near(...)).
inline ::testing::AssertionResult matrix_near(const Eigen::MatrixXd& a,
                                              const Eigen::MatrixXd& b,
                                              const Eigen::MatrixXd& tolerance) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.rows() != tolerance.rows() || a.cols() != tolerance.cols())
    return ::testing::AssertionFailure() << "sizes differ: " << a.rows() << "x" << a.cols() << " against " << b.rows()
                                         << "x" << b.cols() << " (tolerance " << tolerance.rows() << "x"
                                         << tolerance.cols() << ")";
  Eigen::Index wi = 0, wj = 0;
  double worst = -1;
  bool ok = true;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      const double excess = std::abs(a(i, j) - b(i, j)) - tolerance(i, j);
      if (!(excess <= 0)) ok = false;
      if (!(excess <= worst)) worst = excess, wi = i, wj = j;
    }
  if (ok) return ::testing::AssertionSuccess();
  std::ostringstream out;
  out.precision(10);
  out << "\nactual:\n"
      << a << "\nexpected:\n"
      << b << "\ndifference:\n"
      << (a - b) << "\nentry (" << wi << ", " << wj << ") is off by " << std::abs(a(wi, wj) - b(wi, wj))
      << ", tolerance " << tolerance(wi, wj);
  return ::testing::AssertionFailure() << out.str();
}
inline ::testing::AssertionResult matrix_near(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tolerance) {
  return matrix_near(a, b, Eigen::MatrixXd::Constant(a.rows(), a.cols(), tolerance));
}

// A gyro with white noise, quantisation and the DLPF only: no nonlinearity, drift or Earth rate,
// so a linear model describes it exactly up to the noise.
inline DeviceProfile clean_device() {
  DeviceProfile d = load_device("mpu6050");
  d.name = "clean";
  for (auto& a : d.gyro.axis) a = AxisResponse{};
  d.gyro.bias_instability_dps.setConstant(0);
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
