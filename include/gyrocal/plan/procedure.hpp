// Calibration procedures without a rate table: what a person does with the sensor by hand.
//
//   ferraris        six poses and three turns (Ferraris, Grimaldi, Parvis 1995): the sensor rests
//                   on each of its six faces, and turns once through turn_deg about each axis
//                   while that axis points up (pressed against the edge of a box on a table).
//   multi-position  an initial rest for the gyro bias, then poses in varied orientations joined
//                   by rotations by hand (Tedaldi, Pretto, Menegatti, ICRA 2014).
//
// Sign convention: a turn of +turn_deg is counter-clockwise seen from above, i.e. positive by
// the right-hand rule about the sensor axis that points up. A pose is named by its up axis:
// x_p (+x up), x_a (+x down, "against"), and so on; a turn by its axis: x_rot, y_rot, z_rot.
//
// A procedure is a list of steps (rest, move, turn); it is written as JSON ("format":
// "gyrocal.procedure/1"), simulated by simulate_handheld() and explained to the operator by
// procedure_instructions().
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/core/json_fwd.hpp"

namespace gyrocal {

enum class ProcedureKind { ferraris, multi_position };
ProcedureKind parse_procedure(const std::string& name);  // "ferraris", "multi-position"; throws a usage Error
std::optional<ProcedureKind> find_procedure(const std::string& name);  // nullopt for any other name
std::string procedure_names();                                         // "ferraris or multi-position"
std::string to_string(ProcedureKind kind);

enum class StepKind { rest, move, turn };

struct ProcedureStep {
  StepKind kind = StepKind::rest;
  std::string name;                               // rest: pose name (x_p ... or pose_N); turn: x_rot ...
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();  // rest: the sensor-frame direction that points up
  int axis = 2;                                   // turn: the sensor axis turned about (it points up)
  double angle_deg = 0;                           // turn: signed, right-hand rule about the up axis
  double duration_s = 0;
};

struct Procedure {
  ProcedureKind kind = ProcedureKind::ferraris;
  double turn_deg = 360;       // ferraris: each turn, signed
  double hold_s = 3;           // each pose
  double initial_rest_s = 50;  // multi-position: the first rest (gyro bias)
  double move_s = 2;           // each hand motion between poses
  double turn_s = 4;           // ferraris: each turn
  std::vector<ProcedureStep> steps;
  std::string source;  // file it was read from, for messages

  double duration_s() const;
  std::size_t poses() const;  // rest steps
};

struct ProcedureOptions {
  ProcedureKind kind = ProcedureKind::ferraris;
  double turn_deg = 360;
  double hold_s = 0;           // 0: 5 s (ferraris), 3 s (multi-position)
  double initial_rest_s = 50;  // multi-position
  std::size_t poses = 36;      // multi-position
  double move_s = 2;
  double turn_s = 4;
  void validate() const;  // throws a usage Error naming the first setting out of range
};

// Recommended by the method's authors: 12 poses at least (36 better), an initial rest of 50 s.
inline constexpr std::size_t kRecommendedPoses = 12;
inline constexpr double kRecommendedInitialRestS = 50;

Procedure make_procedure(const ProcedureOptions& options);

// What the operator does, step by step, with the sign convention (text for a person).
std::string procedure_instructions(const Procedure& procedure);

// A face of the IMU: the axis that points up and its sign. Its name is the axis and p (+, up) or
// a (-, "against", down): x_p, x_a, y_p, y_a, z_p, z_a.
struct Face {
  int axis = 0;  // 0, 1, 2: x, y, z
  int sign = 1;  // +1: the axis points up; -1: down
  Eigen::Vector3d up() const { return static_cast<double>(sign) * Eigen::Vector3d::Unit(axis); }
  std::string name() const;
  // The face of a name; none for anything but the six names.
  static std::optional<Face> parse(std::string_view name);
  // The six faces in the order x_p, x_a, y_p, y_a, z_p, z_a.
  static const std::array<Face, 6>& all();
  friend bool operator==(const Face&, const Face&) = default;
};
// A turn's name (x_rot, y_rot, z_rot) and the axis of one; none for any other name.
std::string turn_name(int axis);
std::optional<int> turn_axis(std::string_view name);

// The face of an up direction, or none when it is more than max_tilt_deg from every face.
std::optional<Face> face_of(const Eigen::Vector3d& up, double max_tilt_deg = 30);
// The pose name of an up direction near a face (x_p ... z_a), or "" when it is more than
// max_tilt_deg from every face.
std::string face_name(const Eigen::Vector3d& up, double max_tilt_deg = 30);
// The up direction of a face name; throws a usage Error for anything but x_p, x_a, ... z_a.
Eigen::Vector3d face_up(const std::string& name);

Json to_json(const Procedure& procedure);
Procedure procedure_from_json(const Json& doc, const std::string& source);
Procedure read_procedure(const std::string& path);
void write_procedure(const std::string& path, const Procedure& procedure);
// True when the JSON document is a procedure (its "format" is gyrocal.procedure/...).
bool is_procedure(const Json& doc);

}  // namespace gyrocal
