// Which format a log is, by its first bytes; the formats' names; the reader of each; and the
// messages every reader words the same way.
#include <cstring>
#include <fmt/format.h>
#include <sys/stat.h>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/input_file.hpp"

#include "binary_internal.hpp"

namespace gyrocal {

namespace {

bool starts_with(const std::string& head, std::string_view magic) {
  return head.size() >= magic.size() && std::memcmp(head.data(), magic.data(), magic.size()) == 0;
}

}  // namespace

LogFormat detect_log_format(InputFile& in) {
  const std::string head = in.head(16);
  if (starts_with(head, std::string_view("ULog\x01\x12\x35", 7))) return LogFormat::ulog;
  if (starts_with(head, std::string_view("\xa3\x95\x80", 3))) return LogFormat::dataflash;
  if (starts_with(head, "#ROSBAG V2.0\n")) return LogFormat::rosbag1;
  if (starts_with(head, std::string_view("SQLite format 3\0", 16))) return LogFormat::rosbag2_sqlite3;
  if (starts_with(head, std::string_view("\x89MCAP0\r\n", 8))) return LogFormat::mcap;
  return LogFormat::csv;
}

LogFormat detect_log_format(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return LogFormat::rosbag2_folder;
  InputFile in(path);
  return detect_log_format(in);
}

namespace {

constexpr EnumTable<LogFormat, 7> kLogFormats{"log format",
                                              {{{LogFormat::csv, "CSV"},
                                                {LogFormat::ulog, "PX4 ULog"},
                                                {LogFormat::dataflash, "ArduPilot DataFlash"},
                                                {LogFormat::rosbag1, "ROS 1 bag"},
                                                {LogFormat::rosbag2_sqlite3, "rosbag2 sqlite3"},
                                                {LogFormat::mcap, "MCAP"},
                                                {LogFormat::rosbag2_folder, "rosbag2 folder"}}}};

}  // namespace

const char* log_format_name(LogFormat format) { return kLogFormats.name(format).data(); }

namespace internal {

void notify(const LogReadOptions& options, const std::string& message) {
  if (options.notice) options.notice(message);
}

void throw_at_offset(const std::string& path, std::uint64_t offset, const std::string& message) {
  throw Error(fmt::format("{}: byte offset {}: {}", path, offset, message), path, 0);
}

std::unique_ptr<ImuStream> open_imu_stream(const std::string& path, LogFormat format, const LogReadOptions& options) {
  if (format != LogFormat::csv && (options.gyro_lsb_per_dps != 0 || options.accel_lsb_per_g != 0))
    throw_usage(std::string("--lsb-per-dps and --accel-lsb-per-g are for CSV logs in counts: a ") +
                log_format_name(format) + " log is read in its own units");
  // (--rate-hz is not among them: a log with times keeps its own, and allan checks them against it.)
  if (format != LogFormat::csv &&
      (!options.columns.empty() || options.gyro_dps_per_unit > 0 || options.temp_lsb_per_c > 0))
    throw_usage(std::string("--columns, --gyro-unit and --temp-lsb-per-c are for CSV logs: a ") +
                log_format_name(format) + " log names its fields and units itself");
  switch (format) {
    case LogFormat::ulog:
      return open_ulog(path, options);
    case LogFormat::dataflash:
      return open_dataflash(path, options);
    case LogFormat::rosbag1:
      return open_rosbag1(path, options);
    case LogFormat::rosbag2_sqlite3:
    case LogFormat::rosbag2_folder:
      return open_rosbag2(path, options);
    case LogFormat::mcap:
      return open_mcap(path, options);
    case LogFormat::csv:
      break;
  }
  return nullptr;
}

void Where::fail(const std::string& message) const { throw_at_offset(std::string(path), offset, message); }

}  // namespace internal
}  // namespace gyrocal
