// A production line's specification (gyrocal.batch/1, docs/production.md): the procedure each
// unit goes through, how its serial number is read, what is written for it, and the limits it
// must meet.
//
// Every limit is a named figure of merit with its unit in the name (gyro_bias_dps,
// gyro_scale_error_percent, ...) and a bound, min or max or both, in that unit. batch_figures()
// lists the figures, what each is and which procedures give it; a spec that names a figure its
// procedure cannot give, or any key gyrocal does not know, is refused when it is read, before any
// unit is calibrated.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/deploy/export.hpp"
#include "gyrocal/plan/plan.hpp"

namespace gyrocal {

enum class LineProcedure { multi_position, ferraris, rate_table, thermal };
std::string to_string(LineProcedure p);

// Where a unit's serial number comes from.
struct SerialSource {
  enum class Kind { file_name, header, column };
  Kind kind = Kind::file_name;
  // file_name: an ECMAScript regular expression searched in the log's file name (not its folder);
  //   its first group, or the whole match without one, is the serial;
  // header: the key of a comment line at the top of a CSV log ("# serial: A17" or "# ... serial=A17 ...");
  // column: a log column that holds the serial as a whole number, the same on every row.
  std::string pattern;
};

// A serial number names files: letters, digits, '.', '_' and '-', 1 to 64 of them, not starting with '.'.
bool valid_serial(std::string_view serial);

struct LimitSpec {
  std::string figure;  // one of batch_figures()
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};

struct FigureInfo {
  std::string name;         // with its unit: gyro_bias_dps
  std::string unit;         // deg/s
  std::string description;  // what it is, for the docs and the report
  std::vector<LineProcedure> procedures;
  bool needs_static = false;  // from a static part of the log (noise)
};
const std::vector<FigureInfo>& batch_figures();
const FigureInfo* find_figure(std::string_view name);

struct BatchSpec {
  std::string name;  // the line's name, for the report
  LineProcedure procedure = LineProcedure::multi_position;
  std::string plan_path;  // rate_table: the plan, relative to the spec's folder when not absolute
  std::optional<RatePlan> plan;
  std::string model = "linear";  // rate_table: the model written (the limits are judged on a linear fit)
  SerialSource serial;
  // The log's units: counts when set (the readers' --lsb-per-dps, --accel-lsb-per-g).
  double lsb_per_dps = 0, accel_lsb_per_g = 0;
  double full_scale_dps = 250;
  // The static part the noise figures come from, in s after the log's first sample; end 0: the
  // initial rest of a hand-held session, the whole log of a thermal one.
  double static_start_s = 0, static_end_s = 0;
  // Outputs per unit.
  bool write_model = true;
  std::optional<Numeric> c_header;  // the header's numeric form; none: no header
  std::string c_prefix = "gyrocal";
  bool write_px4 = false, write_ardupilot = false, write_report = false;
  std::vector<LimitSpec> limits;
  std::string text;    // the file as read
  std::string sha256;  // of text: a changed spec is a new run of every unit
};

// Reads a spec; base_dir is the folder a relative plan path is taken from (load_plan false: the
// plan's path is kept and not read). Throws an Error naming the key and what it expected.
BatchSpec parse_batch_spec(const std::string& text,
                           const std::string& source,
                           const std::string& base_dir = ".",
                           bool load_plan = true);
BatchSpec read_batch_spec(const std::string& path);

}  // namespace gyrocal
