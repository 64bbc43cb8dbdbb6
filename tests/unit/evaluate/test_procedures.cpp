// compare_procedures: the rate table and the two hand-held procedures on one simulated device.
// What each calibration can and cannot recover is the point of the comparison, so that is what
// is held here: the rate table calibrates no accelerometer and pins the cross-axis terms far
// better than Ferraris' turns; multi-position, with gravity in every pose, calibrates the
// accelerometer best; the sessions' lengths are the plans'; the same seeds give the same numbers.
#include <cmath>
#include <vector>

#include "gyrocal/evaluate/procedures.hpp"
#include "gyrocal/sim/device.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Procedures, EachCalibrationRecoversWhatItsMotionsDetermine) {
  ProcedureComparisonOptions o;
  o.seeds = 2;
  std::vector<double> progress;
  o.progress = [&](double f) { progress.push_back(f); };
  const ProcedureComparison c = compare_procedures(load_device("mpu6050"), o);
  EXPECT_EQ(c.seeds, 2u);
  EXPECT_EQ(c.rate_table.accel_bias_mps2, -1);  // not calibrated
  EXPECT_EQ(c.rate_table.accel_scale, -1);
  for (const ParameterErrors* e : {&c.rate_table, &c.ferraris, &c.multi_position}) {
    EXPECT_GT(e->gyro_bias_dps, 0);
    EXPECT_LT(e->gyro_bias_dps, 0.02) << procedure_comparison_table(c);
    EXPECT_GT(e->gyro_scale, 0);
  }
  EXPECT_LT(c.rate_table.gyro_cross, 0.1 * c.ferraris.gyro_cross);
  EXPECT_LT(c.rate_table.gyro_scale, c.ferraris.gyro_scale);
  EXPECT_LT(c.multi_position.accel_bias_mps2, 0.1 * c.ferraris.accel_bias_mps2);
  EXPECT_LT(c.multi_position.accel_cross, 0.1 * c.ferraris.accel_cross);
  // The logged time of each: the series plan at 30 s holds, the procedures as plan writes them.
  EXPECT_NEAR(c.ferraris.session_s, 67, 0.5);
  EXPECT_GT(c.rate_table.session_s, 10 * c.multi_position.session_s);
  ASSERT_FALSE(progress.empty());
  EXPECT_TRUE(std::is_sorted(progress.begin(), progress.end()));
  EXPECT_DOUBLE_EQ(progress.back(), 1.0);
  // The same seeds, the same numbers.
  ProcedureComparisonOptions same;
  same.seeds = 2;
  const ProcedureComparison again = compare_procedures(load_device("mpu6050"), same);
  EXPECT_EQ(again.multi_position.gyro_scale, c.multi_position.gyro_scale);
  EXPECT_EQ(again.rate_table.gyro_bias_dps, c.rate_table.gyro_bias_dps);
  const std::string table = procedure_comparison_table(c);
  EXPECT_NE(table.find("| accel bias, m/s^2 | - |"), std::string::npos) << table;
}

TEST(Procedures, SettingsOutOfRangeAreUsageErrors) {
  ProcedureComparisonOptions o;
  o.seeds = 0;
  EXPECT_THROW(o.validate(), Error);
  EXPECT_NO_THROW(ProcedureComparisonOptions{}.validate());
}

}  // namespace
}  // namespace gyrocal
