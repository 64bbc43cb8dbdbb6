// The binary log readers against crafted files: each case of the second reliability campaign
// (D26 to D39) that a reader got wrong, refused now with the file, the place and the reason.
#include <filesystem>
#include <fmt/format.h>
#include <sqlite3.h>

#include "gyrocal/core/units.hpp"
#include "gyrocal/log/log.hpp"

#include "support/helpers.hpp"
#include "support/log_writers.hpp"

namespace gyrocal {
namespace {

namespace fs = std::filesystem;
using test::put;
using test::ulog_message;

std::string write_temp(const std::string& name, const std::string& bytes) {
  const fs::path p = test::temp_dir("hostile-" + name) / name;
  test::write_file(p, bytes);
  return p.string();
}

RateLog read(const std::string& path, const std::string& topic = "") {
  LogReadOptions o;
  o.topic = topic;
  return read_log(path, o);
}

// A ULog of one topic: its format, a subscription to msg_id 0, and one 'D' message per payload.
std::string ulog_of(const std::string& format, const std::string& topic, const std::vector<std::string>& payloads) {
  std::string f("ULog\x01\x12\x35\x01", 8);
  put<std::uint64_t>(f, 0);
  f += ulog_message('B', std::string(40, '\0'));
  f += ulog_message('F', topic + ":" + format);
  f += ulog_message('A', std::string(3, '\0') + topic);
  for (const std::string& p : payloads) f += ulog_message('D', std::string(2, '\0') + p);
  return f;
}

template <typename... T>
std::string packed(T... v) {
  std::string s;
  (put(s, v), ...);
  return s;
}

// D26: a field declared smaller than the reader reads it is refused at its definition, before any
// message is read past its bytes.
TEST(HostileLogs, ULogFieldsAreReadAtTheirDeclaredTypeAndCount) {
  const std::string gyro = "uint64_t timestamp;float x;float y;float z;";
  const std::string d = packed<std::uint64_t, float, float, float>(2000, 0.1f, 0.2f, 0.3f);
  test::expect_error(
      [&] { read(write_temp("ts0.ulg", ulog_of(gyro + "uint64_t[0] timestamp_sample;", "sensor_gyro", {d}))); },
      {"byte offset 59", "bad array size in 'uint64_t[0] timestamp_sample'"});
  test::expect_error(
      [&] { read(write_temp("open.ulg", ulog_of(gyro + "uint64_t[ timestamp_sample;", "sensor_gyro", {d}))); },
      {"bad array size in 'uint64_t[ timestamp_sample'"});
  test::expect_error(
      [&] {
        read(write_temp("u8.ulg", ulog_of("uint64_t timestamp;uint64_t timestamp_sample;float dt;float scale;"
                                          "uint8_t samples;uint8_t[32] x;uint8_t[32] y;uint8_t[32] z;",
                                          "sensor_gyro_fifo", {})));
      },
      {"format sensor_gyro_fifo: field x is uint8_t[32]: expected int16_t x[32]"});
  test::expect_error(
      [&] {
        read(write_temp("ti.ulg", ulog_of("uint64_t timestamp;char[8] timestamp_sample;float x;float y;float z;",
                                          "sensor_gyro", {})));
      },
      {"field timestamp_sample is char[8]"});
  test::expect_error(
      [&] { read(write_temp("temp.ulg", ulog_of(gyro + "uint8_t[0] temperature;", "sensor_gyro", {}))); },
      {"bad array size"});
  // A double accelerometer in sensor_combined: once read at a 4-byte stride, now refused.
  test::expect_error(
      [&] {
        read(write_temp("c.ulg", ulog_of("uint64_t timestamp;float[3] gyro_rad;double[3] accelerometer_m_s2;",
                                         "sensor_combined", {})),
             "sensor_combined");
      },
      {"field accelerometer_m_s2 is double[3]: expected float accelerometer_m_s2[3]"});
  test::expect_error(
      [&] {
        read(write_temp("g.ulg", ulog_of("uint64_t timestamp;double[3] gyro_rad;", "sensor_combined", {})),
             "sensor_combined");
      },
      {"field gyro_rad is double[3]: expected float gyro_rad[3]"});
  // What the types allow is read as the types say: a double gyro in sensor_gyro.
  const std::string dbl = packed<std::uint64_t, double, double, double>(5000, 0.5, -0.25, 0.125);
  const RateLog ok =
      read(write_temp("dbl.ulg", ulog_of("uint64_t timestamp;double x;double y;double z;", "sensor_gyro", {dbl})));
  ASSERT_EQ(ok.rows(), 1u);
  EXPECT_DOUBLE_EQ(ok.raw_dps(1)[0], -0.25 * 180 / kPi);
}

// D26: a UNIT label is read at its own letter's size, not as 64 bytes over the next record.
TEST(HostileLogs, DataFlashTextColumnsAreReadAtTheirLetterSize) {
  auto head = [](std::uint8_t type) { return std::string("\xa3\x95", 2) + static_cast<char>(type); };
  std::string f = test::df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  f += test::df_fmt(129, 3 + 8 + 1 + 4, "UNIT", "Qbn", "TimeUS,Id,Label");
  f += test::df_fmt(130, 3 + 8 + 1 + 16, "FMTU", "QBN", "TimeUS,FmtType,UnitIds");
  f += test::df_fmt(131, 3 + 8 + 12, "IMU", "Qfff", "TimeUS,GyrX,GyrY,GyrZ");
  f += head(129) + packed<std::uint64_t>(0) + "E" + "degs";  // 4 bytes, no NUL: the next record follows
  std::string ids = "sEEE";
  ids.resize(16, '\0');
  f += head(130) + packed<std::uint64_t>(0) + static_cast<char>(131) + ids;
  f += head(131) + packed<std::uint64_t, float, float, float>(1000, 0.1f, 0.2f, 0.3f);
  test::expect_error([&] { read(write_temp("unit.bin", f)); }, {"GyrX is in 'degs' by its FMTU and UNIT records"});
  // A UNIT whose Label is a number is no unit table, and its records are not read as text: here the
  // last record of the file, where 64 bytes of label would run past the file's end.
  std::string g = test::df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  g += test::df_fmt(133, 3 + 8 + 12, "GYR", "Qfff", "TimeUS,GyrX,GyrY,GyrZ");
  g += head(133) + packed<std::uint64_t, float, float, float>(1000, 0.5f, 0.25f, 0.125f);
  g += test::df_fmt(177, 13, "UNIT", "QbB", "TimeUS,Id,Label");
  g += head(177) + packed<std::uint64_t>(1) + "dX";
  const RateLog gyr = read(write_temp("unitB.bin", g), "GYR");
  ASSERT_EQ(gyr.rows(), 1u);
  EXPECT_DOUBLE_EQ(gyr.raw_dps(2)[0], 0.125 * 180 / kPi);
}

// D39 and U40: a timestamp that is not a time since boot is refused with its logged value.
TEST(HostileLogs, ULogTimestampsThatAreNotTimesAreRefused) {
  const std::string fl = "float timestamp;float timestamp_sample;float x;float y;float z;";
  test::expect_error(
      [&] {
        read(write_temp("nan.ulg", ulog_of(fl, "sensor_gyro",
                                           {packed<float, float, float, float, float>(NAN, NAN, 0.1f, 0.2f, 0.3f)})));
      },
      {"sensor_gyro timestamp_sample is nan: expected a time in us since boot"});
  const std::string i64 = "int64_t timestamp;int64_t timestamp_sample;float x;float y;float z;";
  test::expect_error(
      [&] {
        read(write_temp("neg.ulg", ulog_of(i64, "sensor_gyro",
                                           {packed<std::int64_t, std::int64_t, float, float, float>(-5000, -5000, 0.1f,
                                                                                                    0.2f, 0.3f)})));
      },
      {"timestamp_sample is -5000: expected a time in us since boot"});
  const std::string u64 = "uint64_t timestamp;uint64_t timestamp_sample;float x;float y;float z;";
  const std::uint64_t near_end = ~std::uint64_t(0) - 10;
  test::expect_error(
      [&] {
        read(write_temp("big.ulg", ulog_of(u64, "sensor_gyro",
                                           {packed<std::uint64_t, std::uint64_t, float, float, float>(
                                               near_end, near_end, 0.1f, 0.2f, 0.3f)})));
      },
      {fmt::format("timestamp_sample is {}", near_end)});
  // A whole-number float time is a time.
  const RateLog ok =
      read(write_temp("f.ulg", ulog_of(fl, "sensor_gyro",
                                       {packed<float, float, float, float, float>(1e6f, 1e6f, 0.1f, 0.2f, 0.3f),
                                        packed<float, float, float, float, float>(2e6f, 2e6f, 0.1f, 0.2f, 0.3f)})));
  ASSERT_EQ(ok.rows(), 2u);
  EXPECT_DOUBLE_EQ(ok.t_s()[1], 2.0);
}

}  // namespace
}  // namespace gyrocal
