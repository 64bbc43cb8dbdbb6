// gyrocal guide's session on simulated hand-held sessions fed sample by sample: the steps it
// accepts, the ones it asks again, and the annotation it gives the fit.
#include <gtest/gtest.h>
#include <string>
#include <vector>

#include "gyrocal/guide/guide.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/sim/handheld.hpp"

namespace gyrocal {
namespace {

struct Fed {
  std::vector<GuideMessage> messages;
  bool finished = false;
  std::size_t rows_at_finish = 0;
};

Fed feed(GuideSession& session, const RateLog& log) {
  Fed run;
  for (std::size_t r = 0; r < log.rows(); ++r) {
    LiveSample s;
    for (int i = 0; i < 3; ++i) {
      s.gyro_dps[i] = log.raw_dps(i)[r];
      s.accel_mps2[i] = log.column(std::string("a") + "xyz"[i])[r];
    }
    s.has_accel = true;
    s.temp_c = log.column("temp")[r];
    session.add(log.t_s()[r], s);
    for (GuideMessage& m : session.take_messages()) run.messages.push_back(m);
    if (session.finished()) {
      run.finished = true;
      run.rows_at_finish = r + 1;
      break;
    }
  }
  return run;
}

std::size_t warnings_with(const Fed& run, const std::string& text) {
  std::size_t n = 0;
  for (const GuideMessage& m : run.messages) n += m.warning && m.text.find(text) != std::string::npos ? 1 : 0;
  return n;
}

Procedure ferraris() {
  ProcedureOptions o;
  o.kind = ProcedureKind::ferraris;
  return make_procedure(o);
}

TEST(Guide, AcceptsEveryStepOfAFerrarisSessionAndNothingElse) {
  GuideOptions o;
  o.procedure = ferraris();
  GuideSession session(o);
  session.declare({"sensor=MPU-6050", "fs_dps=500"});
  EXPECT_EQ(session.full_scale_dps(), 500);
  const RateLog log = simulate_handheld(o.procedure, load_device("mpu6050-hand"));
  const Fed run = feed(session, log);
  ASSERT_TRUE(run.finished);
  EXPECT_FALSE(session.redone());
  EXPECT_EQ(warnings_with(run, ""), 0u);
  EXPECT_EQ(session.view().tally, "rests 9 of 9, turns 3 of 3");
  // It ends in the last rest, once that rest has counted.
  EXPECT_GT(run.rows_at_finish, log.rows() - 100);
  const Parts parts = session.parts();
  ASSERT_EQ(parts.size(), 9u);  // six faces and three turns
  EXPECT_EQ(parts[0].first, "z_p");
  EXPECT_EQ(parts[1].first, "z_rot");
  EXPECT_EQ(parts[1].second.first, parts[0].second.second + 1);
}

TEST(Guide, AsksAgainForAShortRestAWrongFaceAndASaturatedTurn) {
  Procedure p = ferraris();
  const ProcedureStep z_p = p.steps[0], z_rot = p.steps[1], move = p.steps[3], z_a = p.steps[4], y_p = p.steps[12];
  ProcedureStep fast = z_rot, short_rest = z_a;
  fast.duration_s = 1.0;  // 360 deg in 1 s: beyond 250 deg/s
  short_rest.duration_s = 1.6;
  Procedure session_done = p;
  session_done.steps = {z_p, fast, z_p, z_rot, z_p, move, short_rest, move, y_p, move, z_a};
  session_done.steps.insert(session_done.steps.end(), p.steps.begin() + 5, p.steps.end());
  GuideOptions o;
  o.procedure = p;
  GuideSession session(o);
  const Fed run = feed(session, simulate_handheld(session_done, load_device("mpu6050-hand")));
  ASSERT_TRUE(run.finished);
  EXPECT_TRUE(session.redone());
  EXPECT_EQ(warnings_with(run, "the gyro's full scale of 250 deg/s"), 1u);
  EXPECT_EQ(warnings_with(run, "the rest lasted"), 1u);
  EXPECT_EQ(warnings_with(run, "this is y_p up; the step is z_a"), 1u);
  // The annotation holds the turn done again, not the saturated one.
  const Parts parts = session.parts();
  ASSERT_EQ(parts.size(), 9u);
  EXPECT_EQ(parts[1].first, "z_rot");
  EXPECT_GT(parts[1].second.first, 600u);  // after the first turn (5 s + 1 s + 5 s at 100 Hz)
}

TEST(Guide, AMultiPositionSessionCountsItsPoses) {
  ProcedureOptions po;
  po.kind = ProcedureKind::multi_position;
  po.poses = 12;
  po.initial_rest_s = 20;
  GuideOptions o;
  o.procedure = make_procedure(po);
  GuideSession session(o);
  const Fed run = feed(session, simulate_handheld(o.procedure, load_device("mpu6050-hand")));
  ASSERT_TRUE(run.finished);
  EXPECT_EQ(session.view().tally, "rests 13 of 13");
  EXPECT_EQ(session.parts().size(), 13u);
  EXPECT_EQ(session.parts().front().first, "initial_rest");
}

TEST(Guide, AStreamWithoutAnAccelerometerIsRefusedNotGuessed) {
  GuideOptions o;
  o.procedure = ferraris();
  GuideSession session(o);
  LiveSample s;
  session.add(0, s);
  EXPECT_NE(session.refusal().find("no accelerometer"), std::string::npos);
  EXPECT_FALSE(session.finished());
}

TEST(Guide, AStaticSessionWarnsWhenTheSensorMoves) {
  GuideOptions o;
  o.mode = GuideMode::static_log;
  o.minutes = 1;
  GuideSession session(o);
  std::vector<GuideMessage> messages;
  for (int k = 0; k <= 6010 && !session.finished(); ++k) {
    LiveSample s;
    const double t = k * 0.01;
    s.gyro_dps = Eigen::Vector3d(0.1 * std::sin(12.9898 * k), 0.1 * std::cos(78.233 * k), 0.05);
    if (t > 30 && t < 32) s.gyro_dps[2] += 20;  // a knock
    session.add(t, s);
    for (GuideMessage& m : session.take_messages()) messages.push_back(m);
  }
  EXPECT_TRUE(session.finished());
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_TRUE(messages[0].warning);
  EXPECT_NEAR(messages[0].t_s, 30, 1.01);
  EXPECT_FALSE(messages[1].warning);
}

}  // namespace
}  // namespace gyrocal
