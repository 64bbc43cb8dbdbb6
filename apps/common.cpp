#include "common.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <optional>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/sim/device.hpp"

#include "progress.hpp"

namespace gyrocal::cli {

namespace {
bool g_stdout_carries_a_file = false;
}

void check_paths(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
  check_outputs(inputs, outputs);
  for (const std::string& out : outputs) g_stdout_carries_a_file = g_stdout_carries_a_file || out == "-";
}

std::FILE* summary() { return g_stdout_carries_a_file ? stderr : stdout; }

CLI::Validator positive_finite() {
  return CLI::Validator(
      [](std::string& text) {
        const std::optional<double> v = parse_finite(text);
        return v && *v > 0 ? std::string() : "expected a finite number > 0, found '" + clipped(text) + "'";
      },
      "NUMBER > 0");
}

CLI::Validator finite_number() {
  return CLI::Validator(
      [](std::string& text) {
        return parse_finite(text) ? std::string() : "expected a finite number, found '" + clipped(text) + "'";
      },
      "NUMBER");
}

CLI::Validator whole_number() {
  return CLI::Validator(
      [](std::string& text) {
        std::uint64_t v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        return ec == std::errc() && end == text.data() + text.size() && !text.empty()
                   ? std::string()
                   : "expected a whole number from 0 to 18446744073709551615, found '" + clipped(text) + "'";
      },
      "UINT");
}

std::string device_choices() {
  std::string s;
  for (const std::string& name : builtin_device_names()) s += (s.empty() ? "" : ", ") + name;
  return s;
}

// Standard output is flushed first, so that results and messages sent to one terminal or file
// never interleave mid-line. A control character that reached a message from a file is escaped.
void warn(const std::string& message) {
  std::fflush(stdout);
  std::fprintf(stderr, "gyrocal: warning: %s\n", printable(message, true).c_str());
}
void info(const std::string& message) {
  std::fflush(stdout);
  std::fprintf(stderr, "%s\n", printable(message, true).c_str());
}

std::vector<double> parse_number_list(const std::string& text, const std::string& flag) {
  std::vector<double> out;
  for (const std::string& item : split_list(text)) {
    if (item.empty()) throw_usage(flag + ": empty entry in '" + text + "'");
    const std::optional<double> v = parse_finite(item);
    if (!v) throw_usage(flag + ": expected comma-separated finite numbers, found '" + clipped(item) + "'");
    out.push_back(*v);
  }
  if (out.empty()) throw_usage(flag + ": expected comma-separated numbers");
  return out;
}

void add_log_source_flags(CLI::App* cmd, LogSourceFlags& f) {
  const std::string group = "Binary logs (ULog, DataFlash, ROS bags)";
  cmd->add_option("--topic", f.topic,
                  "The gyro stream to read: a ULog topic (sensor_gyro, sensor_gyro_fifo, sensor_combined, vehicle_imu, "
                  "vehicle_angular_velocity), a DataFlash message (IMU, IMU2, IMU3, GYR) or a bag's sensor_msgs/Imu "
                  "topic (default: the raw gyro stream, named on stderr)")
      ->group(group);
  cmd->add_option("--instance", f.instance,
                  "The instance of a multi-instance ULog topic or DataFlash IMU (default: 0, the first)")
      ->check(CLI::Range(0, 255))
      ->group(group);
  const std::string window = "Which rows (every log)";
  cmd->add_option("--start-s", f.start_s,
                  "Read the log from this many seconds after its first sample (a warm-up or a start gap left out)")
      ->check(finite_number())
      ->group(window);
  cmd->add_option("--end-s", f.end_s, "Read the log up to this many seconds after its first sample")
      ->check(positive_finite())
      ->group(window);
  const std::string capture = "CSV without a header or a time column (serial captures)";
  cmd->add_option("--columns", f.columns,
                  "The CSV has no header row: its columns in order, e.g. temp,ax,ay,az,gx,gy,gz (t, gx, gy, gz, wx, "
                  "wy, wz, ax, ay, az, temp are read; other names are carried along)")
      ->group(capture);
  cmd->add_option("--rate-hz", f.rate_hz, "The CSV has no t column: its rows are this many Hz apart, from t = 0 s")
      ->check(positive_finite())
      ->group(capture);
  cmd->add_option("--gyro-unit", f.gyro_unit, "The unit of gx, gy, gz in a CSV: deg/s (default) or rad/s")
      ->group(capture);
  cmd->add_option("--temp-lsb-per-c", f.temp_lsb_per_c,
                  "temp is the sensor's raw count: deg C = count / this + --temp-offset-c (MPU-6050: 340 and 36.53)")
      ->check(positive_finite())
      ->group(capture);
  cmd->add_option("--temp-offset-c", f.temp_offset_c, "The temperature at count 0, deg C (with --temp-lsb-per-c)")
      ->check(finite_number())
      ->group(capture);
}

LogReadOptions log_read_options(const LogSourceFlags& source, double gyro_lsb_per_dps, double accel_lsb_per_g) {
  LogReadOptions read;
  read.topic = source.topic;
  read.instance = source.instance;
  read.start_s = source.start_s;
  read.end_s = source.end_s;
  if (!source.columns.empty()) read.columns = split_list(source.columns);
  read.rate_hz = source.rate_hz;
  if (source.gyro_unit == "rad/s")
    read.gyro_dps_per_unit = 180.0 / kPi;
  else if (!source.gyro_unit.empty() && source.gyro_unit != "deg/s")
    throw_usage("--gyro-unit: expected deg/s or rad/s, not '" + source.gyro_unit + "'");
  read.temp_lsb_per_c = source.temp_lsb_per_c;
  read.temp_offset_c = source.temp_offset_c;
  read.gyro_lsb_per_dps = gyro_lsb_per_dps;
  read.accel_lsb_per_g = accel_lsb_per_g;
  read.validate();
  read.notice = [](const std::string& message) { info(message); };
  return read;
}

void add_segment_flags(CLI::App* cmd, SegmentFlags& f) {
  add_log_source_flags(cmd, f.source);
  cmd->add_option("--plan", f.plan_path,
                  "Plan the log was recorded with (plan.json); needed when the log has no wx,wy,wz");
  cmd->add_option("--settle-s", f.options.settle_s, "Time dropped at each end of every hold, s")
      ->default_val(f.options.settle_s);
  cmd->add_option("--min-hold-s", f.options.min_hold_s, "Shortest constant-rate run taken as a plateau, s")
      ->default_val(f.options.min_hold_s);
  cmd->add_option("--min-samples", f.options.min_samples, "Fewest usable samples a plateau may have")
      ->default_val(f.options.min_samples);
  cmd->add_option("--full-scale-dps", f.options.full_scale_dps,
                  "Gyro range, deg/s: samples at or beyond it are saturated and left out")
      ->default_val(f.options.full_scale_dps);
  cmd->add_flag("--accept-plan-mismatch", f.options.accept_plan_mismatch,
                "Segment by the plan's timing even when it explains fewer than half of the log's rate changes "
                "(a warning instead of an error)");
  cmd->add_option("--lsb-per-dps", f.lsb_per_dps,
                  "Read gx,gy,gz as raw counts with this sensitivity, LSB/(deg/s) (131 for an MPU6050 at +-250 deg/s)")
      ->check(positive_finite());
}

void add_static_flags(CLI::App* cmd, StaticFlags& f, bool counts_flag) {
  const std::string group = "Static intervals (hand-held sessions)";
  StaticOptions& o = f.options;
  cmd->add_option("--static-window-s", o.window_s, "Window of the detector's variance, s")
      ->default_val(o.window_s)
      ->group(group);
  cmd->add_option("--static-threshold", o.threshold,
                  "Static where the accelerometer's window variance (summed over its axes; without one, each gyro "
                  "axis') is below this many times the quietest stretch's")
      ->default_val(o.threshold)
      ->group(group);
  cmd->add_option("--static-max-rate-dps", o.max_rate_dps,
                  "Static also needs the window's mean rate within this of the rest's, deg/s")
      ->default_val(o.max_rate_dps)
      ->group(group);
  cmd->add_option("--min-static-s", o.min_static_s, "Shortest static interval, s")
      ->default_val(o.min_static_s)
      ->group(group);
  cmd->add_option("--static-edge-s", o.edge_s, "Dropped at each end of a static interval, s")
      ->default_val(o.edge_s)
      ->group(group);
  if (!counts_flag) return;
  cmd->add_option("--accel-lsb-per-g", f.accel_lsb_per_g,
                  "Read ax,ay,az as raw counts with this sensitivity, LSB/g (16384 for an MPU-6050 at +-2 g)")
      ->check(positive_finite())
      ->group(group);
}

void print_warnings(const std::vector<std::string>& warnings) {
  for (const std::string& w : warnings) warn(w);
}

SegmentResult segment_log_file(const std::string& log_path, const SegmentFlags& f, RateLog* keep) {
  RatePlan plan;
  const bool with_plan = !f.plan_path.empty();
  if (with_plan) plan = read_plan(f.plan_path);
  LogReadOptions read = log_read_options(f.source, f.lsb_per_dps);
  SegmentResult result;
  if (keep) {  // the rows are wanted: read whole
    Progress progress("read " + log_path);
    read.progress = progress.callback();
    *keep = read_log(log_path, read);
    progress.finish();
    result = segment(*keep, with_plan ? &plan : nullptr, f.options);
  } else {  // streamed, in memory that does not grow with the log
    Progress progress("segment " + log_path);
    read.progress = progress.callback();
    result = segment_file(log_path, read, with_plan ? &plan : nullptr, f.options);
    progress.finish();
  }
  print_warnings(result.warnings);
  return result;
}

}  // namespace gyrocal::cli
