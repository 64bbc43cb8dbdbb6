// What the export's files share apart from their public interface.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "gyrocal/core/random.hpp"
#include "gyrocal/deploy/export.hpp"

namespace gyrocal {

class LinearModel;

// A value as a parameter file holds it: the float the stack keeps, in the shortest text that
// reads back to it. A value the float cannot hold is refused (flight_params.cpp).
StackParameter float_parameter(const std::string& name, double value, const char* unit);

struct ThermalCorrection;
// A thermal model's curve as the stack's parameters, appended to f.parameters, with what the
// stack cannot hold added to f.dropped (thermal_params.cpp).
void thermal_parameters(const ThermalCorrection& tc, FlightStack stack, const ExportOptions& options, ParameterFile& f);

// The thermal part of the C header of a thermal model, whole, in any numeric form
// (thermal_part.cpp): base and form, the header's model and its form (an identity for a thermal
// model alone or with a scale part); golden, the base's golden raw inputs, taken at temperatures
// across the range; upper, the prefix in capitals. Refuses a form that misses its tolerance on the
// thermal golden vectors, or whose fixed point cannot hold the model.
class Compensator;
struct ThermalPart {
  std::string text;
  std::size_t vectors = 0;
  double max_error = 0;  // over its golden vectors: deg/s, or output LSB for q31
};
ThermalPart thermal_part_text(const Model& whole,
                              const Model& base,
                              const Compensator& form,
                              const std::vector<Eigen::Vector3d>& golden,
                              const ExportOptions& o,
                              const std::string& upper);

// A raw output drawn uniformly from the range.
Eigen::Vector3d uniform_in(const ExportRange& range, Rng& rng);
// "(+1.5, -2, +0.25)": a vector in one number format.
std::string vec3(const Eigen::Vector3d& v, const char* format = "{:+.6g}");

// A count as an int16 sensor register gives it: rounded, held to [-32768, 32767]; NaN gives 0.
std::int16_t saturate_int16(double counts);

// The library's rate and flags for one raw input.
struct Reference {
  Eigen::Vector3d rate;
  unsigned flags;
};
Reference reference(const Model& model, const Eigen::Vector3d& raw);
// The input a form actually sees: float-rounded for f32, counts for q31 (as deg/s).
Eigen::Vector3d as_seen(const Eigen::Vector3d& raw, const ExportOptions& options);

// The form's accuracy against the library over the golden vectors and options.test_inputs
// uniform draws from the range (golden.cpp).
ExportAccuracy measure(const Model& model,
                       const Compensator& form,
                       const ExportOptions& options,
                       const ExportRange& range,
                       const std::vector<Eigen::Vector3d>& golden);

// The golden vectors as the header stores them (the library's rates in the form's own type), with
// the header's own self-test run on this host over them: the exact comparison the C code makes.
// Throws Error, writing nothing, when that self-test would fail.
struct Goldens {
  std::string raw_list, rate_list, flag_list;
  std::size_t n = 0;
};
Goldens golden_vectors(const Model& model,
                       const Compensator& form,
                       const ExportOptions& options,
                       const std::vector<Eigen::Vector3d>& golden);

// The header's fit line of a model that keeps its residual RMS and no standard errors.
std::vector<std::string> residual_rms_lines(const Eigen::Vector3d& residual_rms_dps);

// The accelerometer part of a header (accel_part.cpp): its data, its functions, its golden
// vectors and self-test, after measuring the form against the library; refused above its
// tolerance. upper: the prefix in capitals.
std::string accel_part_text(const LinearModel& model, const ExportOptions& options, const std::string& upper);

// The header's template (src/deploy/c_header.h.in) with its holes {{name}} filled: a hole alone
// on its line takes whole lines (its text empty or ending in a newline) in place of that line,
// any other takes its text in place. An unknown hole, a value no hole takes, or a line hole's
// text that does not end its line is an internal Error.
std::string render(const std::string& text, const std::map<std::string, std::string>& holes);
std::string render_c_header(const std::map<std::string, std::string>& holes);

// One section of the C that does not depend on the model (src/deploy/c_header_parts.h.in), its
// markers filled: GR_FN(x) and GR_MACRO(x) by the prefix, GR_REAL by the form's type, GR_KERNEL
// by the model's kernel, GR_VECTORS by the number of golden vectors.
struct CPartNames {
  std::string prefix;
  Numeric numeric = Numeric::f32;
  std::string kernel;       // the kernel's section name (linear, q_table, ...); empty where unused
  std::size_t vectors = 0;  // the golden vectors of the self-test the section belongs to
};
std::string c_part(const std::string& section, const CPartNames& names);

// The cost of one model type's form on one chip, as tests/firmware/run.sh measured it for the
// demo's model of that type: data/firmware_costs.csv, compiled in (chip_costs.cpp).
struct ChipCost {
  std::string chip;  // "Cortex-M4F", "Cortex-M0"
  int code_bytes = 0, data_bytes = 0, stack_bytes = 0, instructions_per_sample = 0;
};
// The rows of model_type in that numeric form, in the file's order (none for a type not measured).
std::vector<ChipCost> chip_costs(const std::string& model_type, Numeric numeric);

}  // namespace gyrocal
