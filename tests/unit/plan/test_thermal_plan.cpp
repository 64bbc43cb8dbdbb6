// Thermal plans (plan/plan.hpp): the static session's chamber schedule, soaks before each run of a
// rate plan, their JSON, and what the simulator's chamber does with them.
#include <cmath>

#include "gyrocal/core/json.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/sim/device.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(ThermalPlan, ACycleSoaksRampsAndComesBack) {
  ThermalPlanOptions o;
  o.from_c = -10;
  o.to_c = 60;
  o.ramp_c_per_min = 1;
  o.soak_min = 30;
  o.cycle = true;
  const RatePlan p = make_thermal_plan(o);
  EXPECT_EQ(p.kind, PlanKind::thermal);
  ASSERT_EQ(p.steps.size(), 1u);
  EXPECT_EQ(p.steps[0].rate_dps, 0);
  EXPECT_DOUBLE_EQ(p.duration_s(), 3 * 1800 + 2 * 4200);
  EXPECT_EQ(p.ambient_c(0), -10);
  EXPECT_EQ(p.ambient_c(1800), -10);
  EXPECT_DOUBLE_EQ(p.ambient_c(1800 + 2100), 25);
  EXPECT_EQ(p.ambient_c(6000 + 1800), 60);
  EXPECT_DOUBLE_EQ(p.ambient_c(7800 + 2100), 25);
  EXPECT_EQ(p.ambient_c(1e9), -10);
  const RatePlan back = plan_from_json(to_json(p), "p.json");
  ASSERT_EQ(back.ambient.size(), p.ambient.size());
  for (std::size_t k = 0; k < p.ambient.size(); ++k) {
    EXPECT_EQ(back.ambient[k].t_s, p.ambient[k].t_s);
    EXPECT_EQ(back.ambient[k].temp_c, p.ambient[k].temp_c);
  }
  EXPECT_NE(thermal_instructions(p).find("-10 deg C"), std::string::npos);
}

TEST(ThermalPlan, RefusesWhatNoChamberDoes) {
  const auto refused = [](ThermalPlanOptions o, const char* flag) {
    test::expect_error([&] { make_thermal_plan(o); }, {flag}, ErrorKind::usage);
  };
  ThermalPlanOptions o;
  o.to_c = o.from_c + 0.5;
  refused(o, "at least 1 deg C apart");
  o = {};
  o.ramp_c_per_min = 0;
  refused(o, "--ramp-c-per-min");
  o = {};
  o.to_c = 500;
  refused(o, "--to-c");
  o = {};
  o.soak_min = -1;
  refused(o, "--soak-min");
  Json doc = to_json(make_thermal_plan({}));
  doc["ambient"][1]["t_s"] = -5;
  test::expect_error([&] { plan_from_json(doc, "bad.json"); }, {"bad.json", "ambient[1]", "t_s"});
  doc = to_json(make_thermal_plan({}));
  doc["ambient"][0]["t_s"] = 1e6;
  test::expect_error([&] { plan_from_json(doc, "bad.json"); }, {"ambient[1]", "no earlier"});
  doc = to_json(make_thermal_plan({}));
  doc["ambient"][0]["temp_c"] = 1000;
  test::expect_error([&] { plan_from_json(doc, "bad.json"); }, {"temp_c"});
}

TEST(ThermalPlan, SoaksComeBeforeEachRunOfTheRatePlan) {
  SeriesPlanOptions s;
  s.max_dps = 10;
  s.frames = {Frame::outer};
  s.timing.hold_s = 10;
  const RatePlan base = make_series_plan(s);
  const RatePlan p = with_soaks(base, {0, 20, 40}, 2, 20);
  ASSERT_EQ(p.steps.size(), 3 * (base.steps.size() + 1));
  EXPECT_EQ(p.steps[0].hold_s, 1200);                      // the first soak: the board is there already
  EXPECT_EQ(p.steps[base.steps.size() + 1].hold_s, 1800);  // 10 min of ramp, then the soak
  const std::vector<PlanPhase> phases = plan_timeline(p);
  for (std::size_t k = 0; k < 3; ++k) {
    const std::size_t soak = k * (base.steps.size() + 1);
    const PlanPhase* hold = nullptr;
    for (const PlanPhase& ph : phases)
      if (ph.step == soak && ph.kind == PhaseKind::hold) hold = &ph;
    ASSERT_NE(hold, nullptr);
    // The chamber is at the soak's temperature by the last 20 min of the soak, and stays there for the run.
    EXPECT_DOUBLE_EQ(p.ambient_c(hold->end_s - 1200), 20.0 * static_cast<double>(k));
    EXPECT_DOUBLE_EQ(p.ambient_c(hold->end_s + 1), 20.0 * static_cast<double>(k));
  }
  test::expect_error([&] { with_soaks(base, {}, 1, 10); }, {"--temperatures"}, ErrorKind::usage);
  test::expect_error([&] { with_soaks(base, {20, 30}, 1, 0); }, {"--soak-min"}, ErrorKind::usage);
}

TEST(ThermalPlan, TheSimulatedBoardFollowsTheChamberThroughItsLags) {
  DeviceProfile d = load_device("mpu6050");
  GyroSpec& g = d.gyro;
  g.noise_density_dps_rthz.setZero();
  g.bias_instability_dps.setZero();
  g.rate_random_walk_dps_rts = 0;
  g.internal_rate_hz = 10;
  g.sample_rate_hz = 10;
  g.lowpass_hz = 0;
  g.lsb_per_dps = 0;
  g.temp_sensor_lsb_per_c = 0;
  ThermalPlanOptions o;
  o.from_c = 0;
  o.to_c = 40;
  o.ramp_c_per_min = 1;
  o.soak_min = 60;
  o.warmup_s = 0;
  const RatePlan plan = make_thermal_plan(o);
  const RateLog log = simulate(plan, d);
  const std::vector<double>& temp = log.column("temp");
  const std::size_t end = log.rows() - 1;
  // After an hour's soak at 40 C: the board there, plus its self-heating and the sensor's offset.
  EXPECT_NEAR(temp[end], 40 + g.temp_rise_c + g.temp_sensor_offset_c, 0.01);
  // On the ramp the board trails the air through its time constant tau: 1200 s into a ramp of r,
  // by r tau (1 - e^(-1200 / tau)).
  const std::size_t mid = static_cast<std::size_t>((3600 + 1200) * 10.0);
  const double air = plan.ambient_c(log.t_s()[mid]);
  const double t = log.t_s()[mid], tau = g.temp_time_constant_s, r = 1.0 / 60;
  const double rise = g.temp_rise_c * (1 - std::exp(-t / tau));
  EXPECT_NEAR(temp[mid] - g.temp_sensor_offset_c - rise, air - r * tau * (1 - std::exp(-1200 / tau)), 0.01);
}

}  // namespace
}  // namespace gyrocal
