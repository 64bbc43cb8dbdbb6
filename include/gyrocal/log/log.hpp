// RateLog: a gyro log in columns, and its CSV form (DESIGN.md section 4).
//
// A log file is CSV with a header row naming its columns, in any order: t (s) and gx, gy, gz
// (raw gyro output, deg/s) are required; wx, wy, wz (true rate from the table, deg/s, about the
// table's x/y/z = outer/middle/inner axes) and temp (deg C) are optional; other numeric columns
// are carried along; ax, ay, az (accelerometer, m/s^2) are read by the hand-held calibration.
// Lines starting with '#' and blank lines are ignored. Time must increase
// strictly. Every value must be a finite number. Logs in raw LSB are read with a sensitivity.
//
// read_log() maps the file and parses it on all cores; LogReader streams it in blocks of rows
// for constant-memory passes (compensate). Both report errors as "file:line: what was expected".
//
// Both also read the loggers' own binary formats, told by their first bytes and never by the
// name: PX4 ULog, ArduPilot DataFlash, ROS 1 bags, and rosbag2 (its sqlite3 .db3 file, its MCAP
// file, or the bag's folder). One gyro stream of the file becomes the columns t, gx, gy, gz, and
// ax, ay, az and temp where the stream carries them, in gyrocal's units (the readers convert rad/s
// to deg/s). LogReadOptions::topic and ::instance choose the stream; without them the reader takes
// the raw gyro stream and says which it took (LogReadOptions::notice). Their errors name the file
// and the byte offset or message. docs/file-formats.md lists what each reader takes.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/core/files.hpp"
#include "gyrocal/core/input_file.hpp"

namespace gyrocal {

struct RateLog {
  std::string source;                        // file name, for messages
  std::string topic;                         // a binary log's stream read (read_log); empty for CSV
  std::vector<std::string> names;            // in file order
  std::vector<std::vector<double>> columns;  // one per name, all the same length

  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
  int index(std::string_view name) const;  // -1 when absent
  bool has(std::string_view name) const { return index(name) >= 0; }
  bool has_true_rate() const { return has("wx") && has("wy") && has("wz"); }
  const std::vector<double>& column(std::string_view name) const;  // throws when absent
  std::vector<double>& column(std::string_view name);
  const std::vector<double>& t_s() const { return column("t"); }
  const std::vector<double>& raw_dps(int axis) const;   // gx, gy, gz
  const std::vector<double>& true_dps(int axis) const;  // wx, wy, wz

  // Line in the source file of data row `row` (1-based), for messages.
  std::size_t line_of(std::size_t row) const;
  // (row, line) marks: row r is on line marks[k].second + (r - marks[k].first) for the last mark
  // with marks[k].first <= r. Kept by the reader; empty for logs built in memory.
  std::vector<std::pair<std::size_t, std::size_t>> line_marks;

  void add_column(std::string name, std::vector<double> values = {});
};

enum class LogFormat { csv, ulog, dataflash, rosbag1, rosbag2_sqlite3, mcap, rosbag2_folder };

// The format of the file (or a rosbag2 folder) at path, by its first bytes; CSV for anything else.
// A pipe's first bytes are gone once this returns: read a pipe with LogReader, which says format().
LogFormat detect_log_format(const std::string& path);
// The same for an opened input, from its first bytes (a pipe's are kept for its reader).
LogFormat detect_log_format(InputFile& in);
const char* log_format_name(LogFormat format);

struct LogReadOptions {
  double gyro_lsb_per_dps = 0;                         // > 0: gx, gy, gz are raw counts, divided by this on reading
  double accel_lsb_per_g = 0;                          // > 0: ax, ay, az are raw counts, times g0 / this (m/s^2)
  unsigned threads = 0;                                // 0: all hardware threads (the result does not depend on it)
  std::function<void(double fraction_done)> progress;  // read_log: called as the file is parsed
  // Binary logs only: the stream to read (a ULog topic, a DataFlash message name, a bag's topic),
  // empty for the raw gyro stream; the instance of a multi-instance one (-1: the first).
  std::string topic;
  int instance = -1;
  // Binary logs only: what the reader chose and converted, and what it warns of, as it happens.
  std::function<void(const std::string& message)> notice;
  // The rows to keep, in seconds after the log's first sample: start_s <= t - t0 <= end_s.
  double start_s = 0;
  double end_s = INFINITY;
  // CSV without a header row (a serial capture): the names of its columns in order, in place of the
  // header; the first line that is not a comment is data. Unknown names are carried along.
  std::vector<std::string> columns;
  // The sensor's sample rate: a CSV without a t column gets t = row / rate_hz, from 0 (0: the log
  // must have t). A log with t keeps its own times (allan checks them against it).
  double rate_hz = 0;
  // CSV units: gx, gy, gz in deg/s times this (180/pi for rad/s; 0: deg/s as they are), and temp
  // as raw counts, temp / temp_lsb_per_c + temp_offset_c (0: deg C as it is).
  double gyro_dps_per_unit = 0;
  double temp_lsb_per_c = 0;
  double temp_offset_c = 0;
  // A usage Error naming the flag: a sensitivity that is negative or not finite, a window that
  // is no window, columns named twice or without gx, gy, gz (and t, unless rate_hz is given).
  void validate() const;
};

// Channels no sensor gives, gathered block by block: a gyro or accelerometer axis constant on every
// sample (a stuck channel, a placeholder), beyond any MEMS sensor's range (4000 deg/s, 40 g: the
// widest ranges made; rad/s read as deg/s gives such values), or sitting at its extreme value on
// many samples (saturated). The readers pass its warnings to LogReadOptions::notice at the end.
class ChannelCheck {
 public:
  void add(const RateLog& block);
  std::vector<std::string> warnings(const std::string& source) const;
  static constexpr double kMaxGyroDps = 4000, kMaxAccelMps2 = 40 * 9.80665;

 private:
  struct Channel {
    std::string name;
    bool accel = false;
    std::size_t n = 0, at_low = 0, at_high = 0;
    double low = INFINITY, high = -INFINITY;
  };
  std::vector<Channel> channels_;
};

// The rows of a log between start_s and end_s after its first sample, block by block: keep()
// drops the others from a block (its line marks kept true) and says when no row can follow.
class TimeWindow {
 public:
  TimeWindow(double start_s, double end_s) : start_s_(start_s), end_s_(end_s) {}
  bool all() const { return start_s_ <= 0 && end_s_ == INFINITY; }
  // False once the block's rows have passed end_s: the rest of the log is outside.
  bool keep(RateLog& block);
  // Throws when no row was kept, naming the window and the log's span.
  void check_kept(const std::string& source) const;

 private:
  double start_s_, end_s_;
  double t0_ = NAN, last_t_ = NAN;
  std::size_t kept_ = 0;
};

RateLog read_log(const std::string& path, const LogReadOptions& options = {});
RateLog parse_log(std::string_view text, const std::string& source, const LogReadOptions& options = {});

// Streams a log file in blocks of rows; memory use does not grow with the file.
class LogReader {
 public:
  LogReader(const std::string& path, const LogReadOptions& options = {});
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  const std::vector<std::string>& names() const;
  // Replaces block's contents with the rows of about the next MiB of the file; false at the end.
  bool next(RateLog& block);
  // Passes over the next n rows without reading their numbers where that is quicker than reading
  // them (a CSV log read without a time window): true, and `skipped` says how many (fewer at the
  // end of the file). Elsewhere false, with nothing done: read the rows with next() instead.
  // Rows skipped are not seen by the checks whose warnings reach LogReadOptions::notice.
  bool skip_rows(std::size_t n, std::size_t& skipped);
  // The text a CSV block holds from now on, in bytes (a row longer is read whole; 0: 1 MiB a core,
  // the default): a reader that wants a few rows here and there parses no more than it needs.
  void set_block_bytes(std::size_t bytes);
  // Where the next row of a CSV log begins, for a reader of the same file to start there: false
  // for a binary log or one read with a time window. seek() starts this reader at a mark of
  // another (rows counted from there on as that reader counted them).
  struct Mark {
    std::uint64_t offset = 0;
    std::size_t line = 0, rows = 0;
    double last_t = NAN;
  };
  bool mark(Mark& m) const;
  bool seek(const Mark& m);
  std::size_t bytes_read() const;
  std::size_t file_size() const;  // 0 for a stream whose size is not known (a pipe)
  LogFormat format() const;
  // A binary log's stream (a ULog topic, a DataFlash message, a bag's topic); empty for CSV.
  std::string topic() const;
  bool ros_topic() const;  // topic() is a ROS topic (a bag's)

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// CSV text: the header line, rows [first, last) in shortest round-trip form, a whole file.
void append_csv_header(std::string& out, const std::vector<std::string>& names);
void append_csv_rows(std::string& out, const RateLog& log, std::size_t first, std::size_t last);
void write_log(const std::string& path, const RateLog& log, const std::string& comment = "", unsigned threads = 0);

// Writes a log block by block (same bytes as write_log of the whole): '#' comment lines, the
// header, then each block's rows. Nothing appears at path until commit().
class LogWriter {
 public:
  // threads: the cores that format rows (0: all); the bytes do not depend on it.
  LogWriter(const std::string& path,
            std::vector<std::string> names,
            const std::string& comment = "",
            unsigned threads = 0);
  void write(const RateLog& block);  // block.names must be the file's
  void commit();
  std::size_t rows() const { return rows_; }

 private:
  AtomicFile file_;
  std::vector<std::string> names_;
  std::vector<std::string> texts_;
  unsigned threads_;
  std::size_t rows_ = 0;
};

}  // namespace gyrocal
