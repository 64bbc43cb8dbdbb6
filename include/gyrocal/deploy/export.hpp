// Export of a model to where the gyro is: a self-contained C header for firmware, or the
// parameter files of PX4 and ArduPilot.
//
// The header carries the kernels of gyrocal/runtime/kernels.inc (the runtime's own code) with
// its model's numbers, in one numeric form:
//   f64  double, equal to the library's compensation within kF64ToleranceDps;
//   f32  float, within kF32ToleranceDps plus kF32RelativeTolerance of the rate over the model's
//        range (above 2048 deg/s one float step is 2.4e-4 deg/s: a fixed 2e-4 cannot be met there);
//   q31  fixed point from int16 counts to int32 rates in 2^-16 deg/s, within 1 output LSB of the
//        library's result for the same counts.
// Each header holds golden vectors computed by the library in double and a self-test; export
// measures the form against the library on many inputs over the model's range and refuses to
// write a header that misses its tolerance.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/models/model.hpp"

namespace gyrocal {

enum class Numeric { f32, f64, q31 };
inline constexpr EnumTable<Numeric, 3> kNumerics{
    "numeric form", {{{Numeric::f32, "f32"}, {Numeric::f64, "f64"}, {Numeric::q31, "q31"}}}};
std::string to_string(Numeric n);
Numeric parse_numeric(const std::string& name);

inline constexpr double kF64ToleranceDps = 1e-9;
inline constexpr double kF32ToleranceDps = 2e-4;
inline constexpr double kF32RelativeTolerance = 0x1p-21;  // 4.8e-7: four float steps of the rate
inline constexpr int kQ31RateFractionBits = 16;           // q31 rates: int32 in units of 2^-16 deg/s
inline constexpr double kQ31RateLsbDps = 1.0 / 65536.0;
// The largest error of the network kernel's tanh in each form, as gyrocal's tests measure it
// (tests/unit/deploy/test_export.cpp) and every network's header states it.
inline constexpr double kTanhMaxErrorF64 = 4e-16, kTanhMaxErrorF32 = 2e-7, kTanhMaxErrorQ31 = 2e-9;
// The tolerance of a numeric form in deg/s for an output of rate_dps (q31: one output LSB).
double tolerance_dps(Numeric n, double rate_dps = 0);
// "2e-4 deg/s + 4.8e-7 |rate|": the tolerance as the header and the messages state it.
std::string tolerance_text(Numeric n);

struct ExportOptions {
  std::string prefix = "gyrocal";  // C names: PREFIX_compensate, ...
  Numeric numeric = Numeric::f32;
  double lsb_per_dps = 0;      // the sensitivity; q31 needs it, the others state it when given
  double accel_lsb_per_g = 0;  // the accelerometer's, for a model with an accelerometer part in q31
  double range_dps = 0;        // > 0: the valid raw output is +-range_dps on every axis
  std::string model_name;      // provenance: the model file's name and SHA-256
  std::string model_sha256;
  std::string header_name;          // the header's file name, for its first line (default PREFIX.h)
  std::size_t test_inputs = 20000;  // inputs of the accuracy measurement (parameter files: up to 2000 of them)
  std::uint64_t seed = 1;
  long long device_id = -1;  // PX4 thermal parameters: the gyro's CAL_GYRO0_ID (0 to 2^32 - 1), -1 when not given
  static constexpr std::size_t kMaxTestInputs = 10000000;
  // Throws a usage Error naming the setting: the sensitivities and the range >= 0 and finite,
  // 1 to kMaxTestInputs test inputs. (The prefix is checked where a C header is made, and what
  // a numeric form needs of a model where the model is known.)
  void validate() const;
};

// Throws a usage Error unless prefix is a C identifier that leaves room for gyrocal's suffixes.
void check_c_prefix(const std::string& prefix);

// The raw outputs a model is valid for, per axis, and where that range comes from.
struct ExportRange {
  Eigen::Vector3d low_dps, high_dps;
  std::string source;
};
ExportRange export_range(const Model& model, const ExportOptions& options);

// A model in one numeric form, evaluated on the host by the runtime's kernels.
class Compensator {
 public:
  virtual ~Compensator() = default;
  // f32 and f64: raw in deg/s (rounded to float first for f32).
  virtual unsigned evaluate(const double raw_dps[3], double rate_dps[3]) const = 0;
  // q31: raw counts in, rates in 2^-16 deg/s out.
  virtual unsigned evaluate_q(const std::int16_t raw_counts[3], std::int32_t rate[3]) const = 0;
  // q31: the same for the counts less o, o in 2^-16 counts (a thermal part's offset), by the
  // kernel's own _less function on a copy of the model's data.
  virtual unsigned evaluate_q_less(const std::int16_t raw_counts[3],
                                   const std::int64_t o[3],
                                   std::int32_t rate[3]) const = 0;
  // The C definitions of the model's data: arrays, then "static const TYPE PREFIX_model = {...};".
  virtual std::string c_definitions(const std::string& prefix) const = 0;
  // The kernel's name without prefix, which is also its section of the kernel text: "linear", "q_nn".
  virtual std::string kernel() const = 0;
  virtual std::size_t data_bytes() const = 0;  // bytes of the model's data in the header
};

// Throws Error when a model cannot be put in this form (a network wider than the kernels hold, a
// fixed-point range that would overflow), saying why.
std::unique_ptr<Compensator> make_compensator(const Model& model, const ExportOptions& options);

// The counts of raw outputs in deg/s: round(raw lsb_per_dps), saturated to int16.
std::int16_t to_counts(double raw_dps, double lsb_per_dps);

// The form's accuracy against the library, on the golden vectors and on test_inputs inputs drawn
// uniformly from the range.
struct ExportAccuracy {
  double max_error_dps = 0;   // f32, f64
  double max_error_lsb = 0;   // q31: |rate - 2^16 library| at most
  double tolerance_used = 0;  // the largest error as a share of its tolerance: at most 1 to export
  Eigen::Vector3d worst_raw_dps = Eigen::Vector3d::Zero();
  std::size_t inputs = 0;
  std::size_t flag_differences = 0;  // inputs whose blind flags differ from the library's
  std::size_t not_evaluable = 0;     // inputs the library itself cannot compensate (non-finite)
};

// At least 32 inputs over the range: zero, sweeps of each axis, points across the whole box and,
// where the model has one, the middle of each blind band.
std::vector<Eigen::Vector3d> golden_inputs(const Model& model, const ExportRange& range);

struct CHeader {
  std::string text;
  ExportAccuracy accuracy;
  ExportRange range;
  std::size_t golden_vectors = 0;
  std::size_t data_bytes = 0;
  // A thermal model's part: its golden vectors across the temperature range, and the largest
  // error on them (deg/s, or output LSB for q31).
  std::size_t thermal_vectors = 0;
  double thermal_max_error = 0;
};
// Throws Error when the form misses its tolerance on any input.
CHeader export_c_header(const Model& model, const ExportOptions& options);

// What the C header of a thermal model computes for one sample, run on this host in the form's
// own arithmetic (the firmware test's host side): the thermal part's offset, then the base's form
// on what is left, or K(T)'s solve for a model with a scale part.
class ThermalHeader {
 public:
  ThermalHeader(const Model& thermal_model, const ExportOptions& options);
  ~ThermalHeader();
  ThermalHeader(const ThermalHeader&) = delete;
  ThermalHeader& operator=(const ThermalHeader&) = delete;
  // f32 and f64: compensate_t of raw in deg/s at temp_c (each rounded to float first for f32).
  unsigned evaluate(const double raw_dps[3], double temp_c, double rate_dps[3]) const;
  // q31: compensate_t_q of counts at temp in 2^-16 deg C, rates in 2^-16 deg/s.
  unsigned evaluate_q(const std::int16_t raw_counts[3], std::int32_t temp, std::int32_t rate[3]) const;
  const Model& base() const;  // the header's model: the base, or an identity

 private:
  struct Data;
  std::unique_ptr<Data> d_;
  ExportOptions o_;
};

// The kernels' text as kernels.inc holds it, and one form's sections with the names filled in: the
// common and numeric sections, then each kernel's (a thermal q31 header adds q_thermal).
const std::string& kernel_source();
std::string kernel_text(const std::string& prefix, Numeric numeric, const std::string& kernel);
std::string kernel_text(const std::string& prefix, Numeric numeric, const std::vector<std::string>& kernels);

// Parameter files of the flight stacks, which hold gyro offsets, and accelerometer offsets and
// per-axis scales (docs/deploying-to-firmware.md).
enum class FlightStack { px4, ardupilot };
inline constexpr EnumTable<FlightStack, 2> kFlightStacks{
    "flight stack", {{{FlightStack::px4, "px4"}, {FlightStack::ardupilot, "ardupilot"}}}};
std::string to_string(FlightStack stack);

// The default of export's check: the rate error the stack leaves, as a share of the rate, that a
// good calibration of a gyro within its datasheet passes: the MPU-6050's sensitivity tolerance
// (+-3 %) and cross-axis sensitivity (+-2 %) together (InvenSense PS-MPU-6000A-00 rev 3.4, 6.1).
inline constexpr double kDefaultMaxDroppedPercent = 5;

// One parameter as the file holds it: the float the stack keeps, and its text in the file.
struct StackParameter {
  std::string name;
  float value = 0;
  std::string text;
  bool integer = false;  // an INT32 parameter (PX4's type 6), else a float (type 9)
};
struct ParameterFile {
  std::string text;
  std::vector<StackParameter> parameters;  // in the file's order
  Eigen::Vector3d offset_rad_s = Eigen::Vector3d::Zero();
  bool accel = false;    // the model's accelerometer part, as offsets and scales
  bool thermal = false;  // a thermal model's curve, as TC_G* (PX4) or INS_TCAL1_* (ArduPilot)
  Eigen::Vector3d accel_offset_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_scale = Eigen::Vector3d::Ones();
  std::vector<std::string> dropped;  // what the stack cannot hold, one line each
  double dropped_percent = 0;        // the gyro rate error the stack leaves, largest share of the rate
  double accel_dropped_percent = 0;  // the same of the specific force
  double dropped_max_dps = 0;        // the largest gyro rate error over the range
  Eigen::Vector3d dropped_worst_raw_dps = Eigen::Vector3d::Zero();
  ExportRange range;
};
// Throws Error when a value is no number the stack can hold (not finite, a float overflow, an
// offset beyond any gyro's full scale, ArduPilot's accelerometer ranges).
ParameterFile export_parameters(const Model& model,
                                FlightStack stack,
                                const ExportOptions& options,
                                const std::string& device);

// export's check of what the stack cannot hold: the gyro's (and the accelerometer's) dropped part
// against max_dropped_percent of the rate, and the gyro's largest rate error against
// max_dropped_dps (0: not checked). Throws Error naming each excess and "Nothing written" unless
// allow_partial; returns the warning a user is given whenever the stack drops anything.
std::string check_dropped(
    const ParameterFile& p, FlightStack stack, double max_dropped_percent, double max_dropped_dps, bool allow_partial);

}  // namespace gyrocal
