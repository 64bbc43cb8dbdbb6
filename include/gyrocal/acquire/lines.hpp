// The lines a sensor sends over a serial port, read into samples: gyrocal's own stream and the
// formats of the common sketches, told apart from the lines themselves or named by --format
// (docs/recording.md). A line is a sample, a header (it declares the columns or the scales), a
// banner (text the sketch prints around its data) or corrupt (it has the format's shape but not
// its numbers); banners and corrupt lines are counted and never read as numbers.
//
//   gyrocal     "# gyrocal-stream/1 key=value ..." once, then t_us,seq,gx,gy,gz,ax,ay,az,temp in
//               counts (the header gives lsb_per_dps, lsb_per_g, temp_lsb_per_c, temp_offset_c)
//   csv         gyrocal's log columns (t, gx, gy, gz, ax, ay, az, temp) named by a header line or
//               by --columns, in deg/s, m/s^2 and deg C, or in counts with the scale flags
//   i2cdevlib   "a/g:" then ax ay az gx gy gz in counts, tab-separated
//   adafruit    Key:value pairs: AccelX.. in m/s^2, GyroX.. in rad/s, Temp in deg C
//   sparkfun    bracketed groups "Acc (mg) [ x, y, z ], Gyr (DPS) [ x, y, z ], Tmp (C) [ t ]",
//               each in the unit its parentheses name
//   tomisuarez  ax,ay,az,gx,gy,gz in counts, six integers, after banners that may say "Fs: N"
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/core/enum_table.hpp"

namespace gyrocal {

enum class StreamFormat { automatic, gyrocal, csv, i2cdevlib, adafruit, sparkfun, tomisuarez };
inline constexpr EnumTable<StreamFormat, 7> kStreamFormats{"line format",
                                                           {{{StreamFormat::automatic, "auto"},
                                                             {StreamFormat::gyrocal, "gyrocal"},
                                                             {StreamFormat::csv, "csv"},
                                                             {StreamFormat::i2cdevlib, "i2cdevlib"},
                                                             {StreamFormat::adafruit, "adafruit"},
                                                             {StreamFormat::sparkfun, "sparkfun"},
                                                             {StreamFormat::tomisuarez, "tomisuarez"}}}};

struct LineOptions {
  StreamFormat format = StreamFormat::automatic;
  std::vector<std::string> columns;  // a CSV without a header: its columns in order
  double lsb_per_dps = 0;            // counts of the gyro; required by the formats in counts
  double accel_lsb_per_g = 0;        // counts of the accelerometer
  double temp_lsb_per_c = 0;         // a temperature in counts: temp_c = counts / this + temp_offset_c
  double temp_offset_c = 0;
  void validate() const;  // usage Errors naming the flag
};

// One sample as it came: the device's time (NaN when it sends none), its sequence number (-1
// without one), the gyro in deg/s, the accelerometer in m/s^2 and the temperature in deg C where
// the line carries them.
struct LiveSample {
  double t_s = std::numeric_limits<double>::quiet_NaN();
  std::int64_t seq = -1;
  Eigen::Vector3d gyro_dps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
  bool has_accel = false;
  double temp_c = std::numeric_limits<double>::quiet_NaN();  // NaN: no temperature
};

enum class LineKind { sample, header, banner, corrupt };

class LineParser {
 public:
  explicit LineParser(LineOptions options);

  // One line, without its line break (a trailing '\r' is ignored). A sample fills out. Throws a
  // usage Error when the format turns out to be in counts and its scale was not given.
  LineKind parse(std::string_view line, LiveSample& out);

  StreamFormat format() const { return format_; }  // automatic until a line decides it
  // What the lines declared: the gyrocal stream's header fields, a sketch's "Fs: N" (0 when none).
  const std::vector<std::string>& declarations() const { return declarations_; }
  double declared_rate_hz() const { return declared_rate_hz_; }
  std::size_t banner_lines() const { return banners_; }
  std::size_t corrupt_lines() const { return corrupt_; }
  std::size_t numeric_lines_without_columns() const { return unnamed_; }

 private:
  LineKind parse_as(StreamFormat f, std::string_view line, LiveSample& out);
  LineKind csv_line(std::string_view line, LiveSample& out);
  LineKind gyrocal_header(std::string_view line);
  LineKind counts_line(std::string_view line, char separator, bool tagged, LiveSample& out);
  void need_counts_scales(StreamFormat f) const;
  void banner(std::string_view line);

  LineOptions o_;
  StreamFormat format_;
  std::vector<std::string> columns_;  // a CSV's, once known
  std::vector<std::string> declarations_;
  double declared_rate_hz_ = 0;
  std::size_t banners_ = 0, corrupt_ = 0, unnamed_ = 0;
  double last_t_us_ = -1, t_wraps_us_ = 0;  // the stream's 32-bit microsecond clock, unwrapped
};

}  // namespace gyrocal
