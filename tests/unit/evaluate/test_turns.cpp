// The turn test on a real recording: the 90 deg turn of tests/data/mpu6050-hand (an MPU-6050
// turned by hand about its x axis between two rests), integrated raw, with the first rest's bias
// removed, and through a model; the values are pinned so that a change of the integration, the
// rest detection or the gravity check shows.
#include <cmath>

#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/turns.hpp"
#include "gyrocal/models/linear.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

RateLog real_turn() { return read_log(test::source_dir() + "/tests/data/mpu6050-hand/rot_90deg_x.csv"); }

TEST(Turns, TheRealNinetyDegreeTurnIsFoundAndIntegrated) {
  const RateLog log = real_turn();
  const LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const TurnTest t = check_turns(log, identity);
  ASSERT_EQ(t.turns.size(), 1u);
  const TurnCheck& c = t.turns.front();
  EXPECT_NEAR(c.start_s, 14.72, 0.005);
  EXPECT_NEAR(c.end_s, 23.98, 0.005);
  // Raw, the MPU-6050's bias of about -3.4 deg/s over the 9 s of the turn takes 26 deg off.
  EXPECT_NEAR(c.raw.rotation_deg, 64.435, 0.001);
  EXPECT_NEAR(c.rest_bias_removed.rotation_deg, 91.721, 0.001);
  // Through the identity the compensated rate is the raw one.
  EXPECT_DOUBLE_EQ(c.compensated.rotation_deg, c.raw.rotation_deg);
  // About x, as turned by hand (within 11 deg); below 180 deg the unwrapped angle is the rotation's.
  EXPECT_NEAR(std::abs(c.rest_bias_removed.axis.x()), 0.9818, 5e-5);
  EXPECT_NEAR(c.rest_bias_removed.unwrapped_deg, c.rest_bias_removed.rotation_deg, 0.5);
  // The rests' gravity directions, an independent measure of a turn about a horizontal axis: here
  // through the raw accelerometer, whose errors (|a| of 8.96 and 9.77 m/s^2 at rest) move it.
  EXPECT_NEAR(c.gravity_moved_deg, 99.870, 0.001);
  ASSERT_EQ(t.rests.size(), 2u);
  EXPECT_NEAR(t.rests[0].raw_mps2, 8.9551, 5e-5);
  EXPECT_NEAR(t.rests[1].raw_mps2, 9.7690, 5e-5);
  EXPECT_EQ(t.rests[0].calibrated_mps2, t.rests[0].raw_mps2);  // no accelerometer part
}

TEST(Turns, AModelsBiasAndScaleReachTheCompensatedAngleOnly) {
  const RateLog log = real_turn();
  // The bias of the first rest, removed by the model: its compensated angle is near the one with
  // the rest's bias removed; a scale of 1/1.1 on every axis takes a tenth off the angle.
  const TurnTest plain = check_turns(log, LinearModel(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()));
  const Eigen::Vector3d bias(-3.4, 1.2, -0.5);
  const TurnTest biased = check_turns(log, LinearModel(bias, Eigen::Matrix3d::Identity()));
  const TurnTest scaled = check_turns(log, LinearModel(bias, 1.1 * Eigen::Matrix3d::Identity()));
  ASSERT_EQ(biased.turns.size(), 1u);
  ASSERT_EQ(scaled.turns.size(), 1u);
  EXPECT_EQ(biased.turns[0].raw.rotation_deg, plain.turns[0].raw.rotation_deg);
  EXPECT_NEAR(biased.turns[0].compensated.rotation_deg, plain.turns[0].rest_bias_removed.rotation_deg, 2.0);
  EXPECT_NEAR(scaled.turns[0].compensated.rotation_deg, biased.turns[0].compensated.rotation_deg / 1.1, 0.5);
}

TEST(Turns, TheJsonHoldsWhatTheTableShows) {
  const LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const TurnTest t = check_turns(real_turn(), identity);
  const Json j = turns_to_json(t, -90);  // a turn either way is judged by its size
  EXPECT_EQ(j["format"], "gyrocal.turns/1");
  EXPECT_EQ(j["expected_deg"], 90.0);
  ASSERT_EQ(j["turns"].size(), 1u);
  const Json& c = j["turns"][0];
  EXPECT_EQ(c["first_row"], t.turns[0].first);
  EXPECT_EQ(c["start_s"], t.turns[0].start_s);
  EXPECT_EQ(c["raw"]["angle_deg"], t.turns[0].raw.rotation_deg);  // under 180 deg: the rotation's angle
  EXPECT_EQ(c["rest_bias_removed"]["error_deg"], t.turns[0].rest_bias_removed.rotation_deg - 90);
  EXPECT_EQ(c["compensated"]["axis"].size(), 3u);
  EXPECT_EQ(c["gravity_moved_deg"], t.turns[0].gravity_moved_deg);
  ASSERT_EQ(j["rests"].size(), 2u);
  EXPECT_EQ(j["rests"][1]["gravity_raw_mps2"], t.rests[1].raw_mps2);
  // Without an expected angle no error is given; a turn over 180 deg is judged by its unwrapped angle.
  const Json plain = turns_to_json(t, 0);
  EXPECT_TRUE(plain["expected_deg"].is_null());
  EXPECT_FALSE(plain["turns"][0]["raw"].contains("error_deg"));
  TurnAngles big;
  big.rotation_deg = 10;
  big.unwrapped_deg = 370;
  EXPECT_EQ(judged_angle_deg(big, 0), 370);
  EXPECT_EQ(judged_angle_deg(t.turns[0].raw, 360), t.turns[0].raw.unwrapped_deg);
}

TEST(Turns, ATurnBelowTheSmallestAngleIsNone) {
  const LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  EXPECT_TRUE(check_turns(real_turn(), identity, StaticOptions{}, 120).turns.empty());
  const std::string table = turns_table(check_turns(real_turn(), identity), 90);
  EXPECT_NE(table.find("(  +1.721)"), std::string::npos) << table;
}

}  // namespace
}  // namespace gyrocal
