#include "gyrocal/plan/procedure.hpp"

#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/plan/plan.hpp"

namespace gyrocal {

namespace {

constexpr EnumTable<ProcedureKind, 2> kKinds{
    "procedure", {{{ProcedureKind::ferraris, "ferraris"}, {ProcedureKind::multi_position, "multi-position"}}}};
constexpr EnumTable<StepKind, 3> kSteps{
    "procedure step", {{{StepKind::rest, "rest"}, {StepKind::move, "move"}, {StepKind::turn, "turn"}}}};

// The longest a procedure's step may last: an hour, s.
constexpr double kMaxStepS = 3600;

ProcedureStep rest(const std::string& name, const Eigen::Vector3d& up, double s) {
  ProcedureStep step;
  step.kind = StepKind::rest;
  step.name = name;
  step.up = up.normalized();
  step.duration_s = s;
  return step;
}

ProcedureStep move(double s) {
  ProcedureStep step;
  step.kind = StepKind::move;
  step.name = "move";
  step.duration_s = s;
  return step;
}

ProcedureStep turn(int axis, double angle_deg, double s) {
  ProcedureStep step;
  step.kind = StepKind::turn;
  step.name = turn_name(axis);
  step.axis = axis;
  step.up = Eigen::Vector3d::Unit(axis);
  step.angle_deg = angle_deg;
  step.duration_s = s;
  return step;
}

// Directions spread evenly over the sphere (a Fibonacci spiral), from +z down to -z.
std::vector<Eigen::Vector3d> spread_directions(std::size_t n) {
  std::vector<Eigen::Vector3d> out;
  const double golden = kPi * (3 - std::sqrt(5.0));
  for (std::size_t k = 0; k < n; ++k) {
    const double z = 1 - 2 * (static_cast<double>(k) + 0.5) / static_cast<double>(n);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    const double phi = golden * static_cast<double>(k);
    out.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  return out;
}

std::string direction_words(const Eigen::Vector3d& up) {
  std::string s;
  for (int i = 0; i < 3; ++i)
    if (std::abs(up[i]) > 0.38)  // within about 67 deg of the axis
      s += fmt::format("{}{}", up[i] > 0 ? '+' : '-', axis_letter(i));
  return s;
}

}  // namespace

ProcedureKind parse_procedure(const std::string& name) { return kKinds.parse(name); }
std::optional<ProcedureKind> find_procedure(const std::string& name) { return kKinds.find(name); }
std::string procedure_names() { return kKinds.expected(); }
std::string to_string(ProcedureKind kind) { return std::string(kKinds.name(kind)); }

double Procedure::duration_s() const {
  double t = 0;
  for (const ProcedureStep& s : steps) t += s.duration_s;
  return t;
}

std::size_t Procedure::poses() const {
  std::size_t n = 0;
  for (const ProcedureStep& s : steps) n += s.kind == StepKind::rest;
  return n;
}

void ProcedureOptions::validate() const {
  auto check = [](double v, double lo, double hi, const char* flag) {
    if (!(v >= lo && v <= hi)) throw_usage(fmt::format("{}: expected {:g} to {:g}, not {:g}", flag, lo, hi, v));
  };
  if (!(std::abs(turn_deg) >= 90 && std::abs(turn_deg) <= 720))
    throw_usage(fmt::format("--turn-deg: expected a turn of 90 to 720 deg either way, not {:g}", turn_deg));
  if (hold_s != 0) check(hold_s, 0.5, kMaxStepS, "--hold-s");
  check(initial_rest_s, 1, kMaxStepS, "--initial-rest-s");
  check(move_s, 0.5, 60, "--move-s");
  check(turn_s, 1, 60, "--turn-s");
  if (kind == ProcedureKind::multi_position && !(poses >= 4 && poses <= 1000))
    throw_usage(fmt::format("--poses: expected 4 to 1000 poses, not {}", poses));
}

Procedure make_procedure(const ProcedureOptions& o) {
  o.validate();
  Procedure p;
  p.kind = o.kind;
  p.turn_deg = o.turn_deg;
  p.move_s = o.move_s;
  p.turn_s = o.turn_s;
  if (o.kind == ProcedureKind::ferraris) {
    p.hold_s = o.hold_s > 0 ? o.hold_s : 5;
    p.initial_rest_s = 0;
    // Each face; the turn about an axis starts and ends in the pose with that axis up.
    const struct {
      const char* name;
      int axis;
      bool turn;
    } order[] = {{"z_p", 2, true},  {"z_a", 2, false}, {"x_p", 0, true},
                 {"x_a", 0, false}, {"y_p", 1, true},  {"y_a", 1, false}};
    for (const auto& face : order) {
      if (!p.steps.empty()) p.steps.push_back(move(o.move_s));
      p.steps.push_back(rest(face.name, face_up(face.name), p.hold_s));
      if (face.turn) {
        p.steps.push_back(turn(face.axis, o.turn_deg, o.turn_s));
        p.steps.push_back(rest(face.name, face_up(face.name), p.hold_s));
      }
    }
  } else {
    p.hold_s = o.hold_s > 0 ? o.hold_s : 3;
    p.initial_rest_s = o.initial_rest_s;
    p.steps.push_back(rest("initial_rest", Eigen::Vector3d::UnitZ(), o.initial_rest_s));
    const std::vector<Eigen::Vector3d> dirs = spread_directions(o.poses);
    for (std::size_t k = 0; k < dirs.size(); ++k) {
      p.steps.push_back(move(o.move_s));
      p.steps.push_back(rest(fmt::format("pose_{}", k + 1), dirs[k], p.hold_s));
    }
  }
  return p;
}

std::string Face::name() const { return fmt::format("{}_{}", axis_letter(axis), sign > 0 ? 'p' : 'a'); }

std::optional<Face> Face::parse(std::string_view name) {
  if (name.size() == 3 && name[1] == '_' && (name[2] == 'p' || name[2] == 'a') && name[0] >= 'x' && name[0] <= 'z')
    return Face{name[0] - 'x', name[2] == 'p' ? 1 : -1};
  return std::nullopt;
}

const std::array<Face, 6>& Face::all() {
  static const std::array<Face, 6> faces = {Face{0, 1}, Face{0, -1}, Face{1, 1}, Face{1, -1}, Face{2, 1}, Face{2, -1}};
  return faces;
}

std::string turn_name(int axis) { return fmt::format("{}_rot", axis_letter(axis)); }

std::optional<int> turn_axis(std::string_view name) {
  if (name.size() == 5 && name.substr(1) == "_rot" && name[0] >= 'x' && name[0] <= 'z') return name[0] - 'x';
  return std::nullopt;
}

std::optional<Face> face_of(const Eigen::Vector3d& up, double max_tilt_deg) {
  const Eigen::Vector3d u = up.normalized();
  Eigen::Index i = 0;
  u.cwiseAbs().maxCoeff(&i);
  if (std::acos(std::min(1.0, std::abs(u[i]))) > max_tilt_deg * kDegToRad) return std::nullopt;
  return Face{static_cast<int>(i), u[i] > 0 ? 1 : -1};
}

std::string face_name(const Eigen::Vector3d& up, double max_tilt_deg) {
  const std::optional<Face> f = face_of(up, max_tilt_deg);
  return f ? f->name() : std::string();
}

Eigen::Vector3d face_up(const std::string& name) {
  if (const std::optional<Face> f = Face::parse(name)) return f->up();
  throw_usage("'" + name + "' is not a face: expected x_p, x_a, y_p, y_a, z_p or z_a (axis up, axis down)");
}

std::string procedure_instructions(const Procedure& p) {
  std::string s;
  if (p.kind == ProcedureKind::ferraris) {
    s += "Six poses and three turns (Ferraris et al. 1995). You need a flat, level table and a box with square\n"
         "edges; fix the sensor in the box with its axes along the box's edges.\n"
         "Keep the sensor still during every rest; start logging before step 1 and stop after the last.\n"
         "Sign convention: a positive turn is counter-clockwise seen from above (right-hand rule about\n"
         "the axis that points up). A turn the other way is also recognised; say so with a negative\n"
         "--turn-deg, or let fit read the direction from the data.\n\n";
  } else {
    s += "Multi-position calibration (Tedaldi et al. 2014). You need nothing but a steady surface or hands.\n"
         "Start logging, leave the sensor still for the initial rest (it gives the gyro bias), then put it\n"
         "into each pose in turn and hold it still. The orientations need not be exact: what matters is\n"
         "that the poses point every axis up and down and that each rotation between them is smooth.\n\n";
  }
  int k = 0;
  for (const ProcedureStep& st : p.steps) {
    switch (st.kind) {
      case StepKind::rest:
        if (p.kind == ProcedureKind::ferraris) {
          const Eigen::Vector3d& u = st.up;
          Eigen::Index i = 0;
          u.cwiseAbs().maxCoeff(&i);
          s += fmt::format("{:3}. {}: rest {:g} s with the {}{} axis pointing up\n", ++k, st.name, st.duration_s,
                           u[i] > 0 ? '+' : '-', axis_letter(static_cast<int>(i)));
        } else if (st.name == "initial_rest") {
          s += fmt::format("{:3}. initial rest: {:g} s still, any orientation (flat on the table is easiest)\n", ++k,
                           st.duration_s);
        } else {
          s += fmt::format("{:3}. {}: hold {:g} s still with {} pointing up (up = [{:+.2f}, {:+.2f}, {:+.2f}])\n", ++k,
                           st.name, st.duration_s, direction_words(st.up), st.up[0], st.up[1], st.up[2]);
        }
        break;
      case StepKind::move:
        s += fmt::format("{:3}. move smoothly to the next pose (about {:g} s)\n", ++k, st.duration_s);
        break;
      case StepKind::turn:
        s += fmt::format(
            "{:3}. {}: keep the box pressed against a fixed edge and turn it {:g} deg {} about the vertical\n"
            "     (+{} up), in about {:g} s, back to where it started\n",
            ++k, st.name, std::abs(st.angle_deg), st.angle_deg > 0 ? "counter-clockwise" : "clockwise",
            axis_letter(st.axis), st.duration_s);
        break;
    }
  }
  s += fmt::format("\n{} rests, {:.0f} s in all.\n", p.poses(), p.duration_s());
  return s;
}

Json to_json(const Procedure& p) {
  Json steps = Json::array();
  for (const ProcedureStep& s : p.steps) {
    Json j = {{"kind", std::string(kSteps.name(s.kind))}, {"name", s.name}, {"duration_s", s.duration_s}};
    if (s.kind == StepKind::rest) j["up"] = to_json(s.up);
    if (s.kind == StepKind::turn) {
      j["axis"] = std::string(1, axis_letter(s.axis));
      j["angle_deg"] = s.angle_deg;
    }
    steps.push_back(j);
  }
  return {{"format", format_tag("procedure", 1)},
          {"procedure", to_string(p.kind)},
          {"turn_deg", p.turn_deg},
          {"hold_s", p.hold_s},
          {"initial_rest_s", p.initial_rest_s},
          {"move_s", p.move_s},
          {"turn_s", p.turn_s},
          {"steps", steps}};
}

bool is_procedure(const Json& doc) {
  return doc.is_object() && doc.contains("format") && doc["format"].is_string() &&
         doc["format"].get<std::string>().starts_with("gyrocal.procedure/");
}

Procedure procedure_from_json(const Json& doc, const std::string& source) {
  check_format(doc, "procedure", 1, source);
  const JsonObject o(doc, source);
  Procedure p;
  p.source = source;
  const std::string kind = o.string("procedure");
  try {
    p.kind = parse_procedure(kind);
  } catch (const Error&) {
    o.fail("procedure", "\"ferraris\" or \"multi-position\"");
  }
  p.turn_deg = o.number_or("turn_deg", 360);
  p.hold_s = o.non_negative_or("hold_s", 3);
  p.initial_rest_s = o.non_negative_or("initial_rest_s", 0);
  p.move_s = o.non_negative_or("move_s", 2);
  p.turn_s = o.non_negative_or("turn_s", 4);
  const Json& steps = o.array("steps");
  if (steps.empty() || steps.size() > 100000) o.fail("steps", "1 to 100000 steps");
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const JsonObject j(steps[k], source, fmt::format("steps[{}]", k));
    ProcedureStep s;
    try {
      s.kind = kSteps.parse(j.string("kind"));
    } catch (const Error&) {
      j.fail("kind", "\"rest\", \"move\" or \"turn\"");
    }
    s.name = j.string_or("name", "");
    s.duration_s = j.positive("duration_s");
    if (s.duration_s > kMaxStepS) j.fail("duration_s", fmt::format("at most {:g} s", kMaxStepS));
    if (s.kind == StepKind::rest) {
      s.up = j.vector3("up");
      if (!(s.up.norm() > 1e-6)) j.fail("up", "a nonzero direction");
      s.up.normalize();
    }
    if (s.kind == StepKind::turn) {
      const std::string a = j.string("axis");
      if (a != "x" && a != "y" && a != "z") j.fail("axis", "\"x\", \"y\" or \"z\"");
      s.axis = a[0] - 'x';
      s.up = Eigen::Vector3d::Unit(s.axis);
      s.angle_deg = j.number("angle_deg");
      if (!(std::abs(s.angle_deg) <= 3600)) j.fail("angle_deg", "at most 3600 deg either way");
    }
    p.steps.push_back(s);
  }
  if (p.steps.front().kind != StepKind::rest) o.fail("steps", "a rest first");
  return p;
}

Procedure read_procedure(const std::string& path) {
  return with_json_errors(path, [&] { return procedure_from_json(read_json_file(path), path); });
}

void write_procedure(const std::string& path, const Procedure& p) { write_json_file(path, to_json(p)); }

}  // namespace gyrocal
