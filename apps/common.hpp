// Shared pieces of the gyrocal program's verbs. Each verb lives in its own file and registers a
// CLI11 subcommand; the work itself is done by the library.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "gyrocal/acquire/record.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/report/calibration_report.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/segment/static_detect.hpp"

namespace gyrocal::cli {

// Each verb adds its subcommand; the callback runs when the verb is chosen.
void add_plan(CLI::App& app);
void add_simulate(CLI::App& app);
void add_segment(CLI::App& app);
void add_fit(CLI::App& app);
void add_validate(CLI::App& app);
void add_compensate(CLI::App& app);
void add_demo(CLI::App& app);
void add_reproduce(CLI::App& app);
void add_compare(CLI::App& app);
void add_compare_procedures(CLI::App& app);
void add_metrics(CLI::App& app);
void add_allan(CLI::App& app);
void add_export(CLI::App& app);
void add_convert(CLI::App& app);
void add_stats(CLI::App& app);
void add_record(CLI::App& app);
void add_guide(CLI::App& app);
void add_report(CLI::App& app);
void add_batch(CLI::App& app);

// Before anything is read: refuses, as a usage error, an output that is the same file as an input
// or another output. When an output is "-" (standard output), the verb's summary goes to standard
// error instead (summary()).
void check_paths(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs);
std::FILE* summary();

// Checks of a flag's text, run before CLI11 converts it: a finite number > 0; a finite number; a
// whole number from 0 to 18446744073709551615 (seeds and counts, which would otherwise wrap).
CLI::Validator positive_finite();
CLI::Validator finite_number();
CLI::Validator whole_number();

// "paper, mpu6050, mpu6050-hand": the built-in device profiles, for a flag's help.
std::string device_choices();

void warn(const std::string& message);
void info(const std::string& message);  // to stderr: keeps stdout for the results
std::vector<double> parse_number_list(const std::string& text, const std::string& flag);

// Which stream of a binary log (ULog, DataFlash, ROS bag) a verb reads: --topic, --instance.
struct LogSourceFlags {
  std::string topic;
  int instance = -1;
  double start_s = 0, end_s = INFINITY;  // --start-s, --end-s
  std::string columns, gyro_unit;        // --columns, --gyro-unit
  double rate_hz = 0, temp_lsb_per_c = 0, temp_offset_c = 0;
};
void add_log_source_flags(CLI::App* cmd, LogSourceFlags& flags);
// The options to read a log with: the stream, counts' sensitivities, the readers' notices on stderr.
LogReadOptions log_read_options(const LogSourceFlags& source, double gyro_lsb_per_dps = 0, double accel_lsb_per_g = 0);

// Flags of segmentation, shared by segment, fit and validate.
struct SegmentFlags {
  SegmentOptions options;
  double lsb_per_dps = 0;
  std::string plan_path;
  LogSourceFlags source;
};
void add_segment_flags(CLI::App* cmd, SegmentFlags& flags);
// Reads the log (and plan, when given) and segments it, printing warnings.
// keep, when given, receives the log itself.
SegmentResult segment_log_file(const std::string& log_path, const SegmentFlags& flags, RateLog* keep = nullptr);
void print_warnings(const std::vector<std::string>& warnings);

// Flags of the static-interval detector (hand-held sessions), shared by fit and validate.
struct StaticFlags {
  StaticOptions options;
  double accel_lsb_per_g = 0;
};
// counts_flag: with --accel-lsb-per-g (a verb that reads a log; guide's device flags have their own).
void add_static_flags(CLI::App* cmd, StaticFlags& flags, bool counts_flag = true);

// The device a verb records from (record, guide): --port or --iio, and how its lines read.
struct DeviceFlags {
  std::string port, iio, iio_node, format = "auto", columns;
  RecordOptions o;
  // Checks the flags and fills o; returns the device's path (the port, or the IIO node).
  const std::string& prepare(const std::string& verb);
  RecordSummary record(const std::string& out) const;
};
void add_device_flags(CLI::App* cmd, DeviceFlags& flags);
// What a recording received, how it ended; throws when the log could not be written on.
void print_record_summary(const std::string& out_path, const RecordSummary& summary);

// The command line, kept by main for the reports' provenance.
void set_command_line(int argc, char** argv);
// The one line of a page that may differ between runs: "Written TIME by gyrocal VERSION."
// (SOURCE_DATE_EPOCH fixes the time).
std::string generated_line();
// Writes the HTML report of input (its command line and the SHA-256 of input_paths filled in).
void write_report(const std::string& path, ReportInput& input, const std::vector<std::string>& input_paths);

}  // namespace gyrocal::cli
