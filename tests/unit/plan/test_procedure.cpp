// The hand-held procedures: their steps, their files, and what they refuse.
#include <Eigen/Geometry>
#include <cmath>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <set>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/lm.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/rotation.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/segment/static_detect.hpp"
#include "gyrocal/sim/handheld.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Procedure, FerrarisHasSixFacesAndThreeTurnsAndRoundTrips) {
  ProcedureOptions o;
  o.turn_deg = -360;
  const Procedure p = make_procedure(o);
  int turns = 0;
  std::set<std::string> faces;
  for (const ProcedureStep& s : p.steps) {
    if (s.kind == StepKind::turn) {
      ++turns;
      EXPECT_EQ(s.angle_deg, -360);
    }
    if (s.kind == StepKind::rest) faces.insert(s.name);
  }
  EXPECT_EQ(turns, 3);
  EXPECT_EQ(faces, (std::set<std::string>{"x_p", "x_a", "y_p", "y_a", "z_p", "z_a"}));
  const Procedure back = procedure_from_json(to_json(p), "round trip");
  EXPECT_EQ(to_json(back), to_json(p));
  const std::string text = procedure_instructions(p);
  EXPECT_NE(text.find("clockwise"), std::string::npos);
  EXPECT_NE(text.find("right-hand rule"), std::string::npos);
  EXPECT_EQ(face_name(Eigen::Vector3d(0.1, -0.05, -1)), "z_a");
  EXPECT_EQ(face_name(Eigen::Vector3d(1, 1, 0)), "");
}

TEST(Procedure, RefusesWhatNoOneCanDo) {
  ProcedureOptions o;
  o.turn_deg = 10;
  test::expect_error([&] { make_procedure(o); }, {"--turn-deg"}, ErrorKind::usage);
  o = ProcedureOptions{};
  o.kind = ProcedureKind::multi_position;
  o.poses = 2;
  test::expect_error([&] { make_procedure(o); }, {"--poses"}, ErrorKind::usage);
  Json doc = to_json(make_procedure(ProcedureOptions{}));
  doc["steps"][0]["kind"] = "jump";
  test::expect_error([&] { procedure_from_json(doc, "p.json"); }, {"p.json", "steps[0]", "kind"});
}

}  // namespace
}  // namespace gyrocal
