// The simulator's thermal model against its definition (include/gyrocal/sim/device.hpp): the die
// warming up from power-on, the MEMS element behind it through a first-order lag, the bias a
// tempco plus a curve no polynomial fits, the temperature sensor's steps and offset.
#include <Eigen/QR>
#include <cmath>

#include "gyrocal/core/json.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/sim/device.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// bmi088 with every noise and every rate term off, sampled at 10 Hz: its output is its bias.
DeviceProfile quiet_bmi088() {
  DeviceProfile d = load_device("bmi088");
  GyroSpec& g = d.gyro;
  g.noise_density_dps_rthz.setZero();
  g.bias_instability_dps.setZero();
  g.rate_random_walk_dps_rts = 0;
  g.lsb_per_dps = 0;
  g.lowpass_hz = 0;
  g.internal_rate_hz = 10;
  g.sample_rate_hz = 10;
  d.table.earth_rate_dph = 0;
  d.table.rate_noise_dps = 0;
  return d;
}

TEST(ThermalSim, TheBiasFollowsTheMemsTemperatureThroughItsLag) {
  const DeviceProfile d = quiet_bmi088();
  const GyroSpec& g = d.gyro;
  ASSERT_EQ(g.mems_lag_s, 60);
  RatePlan plan = make_static_plan(1500);
  plan.warmup_s = 0;  // power-on at the first sample
  const RateLog log = simulate(plan, d);
  const std::vector<double>& t = log.t_s();
  const std::vector<double>& temp = log.column("temp");
  ASSERT_GT(t.size(), 14000u);
  // The lag's definition, integrated here in small steps: dT_mems/dt = (T_die - T_mems) / lag.
  auto die = [&](double s) { return g.temp_start_c + g.temp_rise_c * (1 - std::exp(-s / g.temp_time_constant_s)); };
  double mems = g.temp_start_c, s = 0;
  double largest_lag_effect = 0;
  for (std::size_t k = 0; k < t.size(); k += 50) {
    const double h = 1e-3;
    for (; s + h <= t[k]; s += h) {
      const double k1 = (die(s) - mems) / g.mems_lag_s;
      const double k2 = (die(s + h / 2) - (mems + h / 2 * k1)) / g.mems_lag_s;
      const double k3 = (die(s + h / 2) - (mems + h / 2 * k2)) / g.mems_lag_s;
      const double k4 = (die(s + h) - (mems + h * k3)) / g.mems_lag_s;
      mems += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    const double rise_c = mems - g.temp_start_c;
    for (int i = 0; i < 3; ++i) {
      const double bias =
          g.bias_dps[i] + g.bias_tempco_dps_per_c[i] * rise_c + g.bias_curve_dps[i] * std::expm1(rise_c / 30.0);
      EXPECT_NEAR(log.raw_dps(i)[k], bias, 2e-6) << "axis " << i << " at " << t[k] << " s";
      // Without the lag the bias would follow the die: at the start of the warm-up that differs.
      const double die_rise_c = die(t[k]) - g.temp_start_c;
      const double no_lag =
          g.bias_dps[i] + g.bias_tempco_dps_per_c[i] * die_rise_c + g.bias_curve_dps[i] * std::expm1(die_rise_c / 30.0);
      largest_lag_effect = std::max(largest_lag_effect, std::abs(no_lag - bias));
    }
    // The sensor reports the die's temperature, in its steps of 0.125 deg C.
    EXPECT_NEAR(temp[k], std::round(die(t[k]) * 8) / 8, 1e-9) << t[k];
  }
  EXPECT_GT(largest_lag_effect, 0.005);  // deg/s: the lag is seen in the rate
}

TEST(ThermalSim, TheCurveIsNoCubic) {
  // Over the bmi088's 8 deg C warm-up the curve is gentle; over a chamber's 70 deg C a cubic in T
  // fitted to it by least squares leaves a residual the simulator's data shows.
  const GyroSpec g = load_device("bmi088").gyro;
  std::vector<double> x, y;
  for (double T = -10; T <= 60; T += 0.5) {
    x.push_back(T - 25);
    y.push_back(g.bias_curve_dps[0] * std::expm1((T - 25) / g.bias_curve_width_c));
  }
  Eigen::MatrixXd A(x.size(), 4);
  Eigen::VectorXd b(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    for (int p = 0; p < 4; ++p) A(static_cast<Eigen::Index>(k), p) = std::pow(x[k] / 35, p);
    b[static_cast<Eigen::Index>(k)] = y[k];
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
  const double residual = (A * c - b).cwiseAbs().maxCoeff();
  EXPECT_GT(residual, 1e-4);  // deg/s: above what a day's averaging resolves of a good gyro
  EXPECT_LT(residual, 1e-2);  // and smooth: a cubic takes nearly all of it
}

TEST(ThermalSim, ProfilesReadAndWriteTheirThermalTerms) {
  const DeviceProfile b = load_device("bmi088");
  EXPECT_EQ(b.gyro.bias_tempco_dps_per_c[0], 0.015);  // the datasheet's TCO
  EXPECT_EQ(b.gyro.scale_tempco_ppm_per_c[0], 300);   // its TCS, 0.03 %/K
  EXPECT_EQ(b.gyro.temp_sensor_lsb_per_c, 8);         // 0.125 deg C a step
  const Json doc = to_json(b);
  const DeviceProfile again = profile_from_json(doc, "round trip");
  EXPECT_EQ(again.gyro.bias_curve_dps, b.gyro.bias_curve_dps);
  EXPECT_EQ(again.gyro.mems_lag_s, b.gyro.mems_lag_s);
  EXPECT_EQ(again.gyro.temp_sensor_lsb_per_c, b.gyro.temp_sensor_lsb_per_c);
  // A profile without the new terms is written as before.
  const Json old = to_json(load_device("paper"));
  EXPECT_FALSE(old["gyro"]["temperature"].contains("mems_lag_s"));
  EXPECT_FALSE(old["gyro"]["temperature"].contains("bias_curve_dps"));
  // The MPU-6050's temperature sensor, from its datasheet: 340 LSB per deg C.
  EXPECT_EQ(load_device("mpu6050").gyro.temp_sensor_lsb_per_c, 340);
  EXPECT_EQ(load_device("mpu6050-hand").gyro.temp_sensor_lsb_per_c, 340);
  // Out of range: refused, naming the field.
  const auto refused = [&](const char* key, double value, const char* text) {
    Json bad = doc;
    bad["gyro"]["temperature"][key] = value;
    test::expect_error([&] { profile_from_json(bad, "bad.json"); }, {key, text});
  };
  refused("bias_curve_width_c", 0.5, ">= 1");
  refused("mems_lag_s", -1, "");
  refused("sensor_lsb_per_c", -8, "");
}

}  // namespace
}  // namespace gyrocal
