// The serial line formats: a sample line of each, written here from the format each sketch
// prints, read into the same sample; banners and corrupt lines told apart and never read as
// numbers; a format in counts refused without its scales.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <string>
#include <vector>

#include "gyrocal/acquire/iio.hpp"
#include "gyrocal/acquire/lines.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/units.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

constexpr double kDegPerRad = 180.0 / kPi;

struct Fed {
  std::vector<LiveSample> samples;
  std::vector<LineKind> kinds;
};

Fed feed(LineParser& p, const std::vector<std::string>& lines) {
  Fed f;
  for (const std::string& l : lines) {
    LiveSample s;
    f.kinds.push_back(p.parse(l, s));
    if (f.kinds.back() == LineKind::sample) f.samples.push_back(s);
  }
  return f;
}

// One line through a new parser (for the refusals).
void parse_one(const std::string& line) {
  LineParser q{LineOptions{}};
  LiveSample s;
  q.parse(line, s);
}

LineOptions counts() {
  LineOptions o;
  o.lsb_per_dps = 131;
  o.accel_lsb_per_g = 16384;
  return o;
}

TEST(Lines, GyrocalStreamHeaderScalesTheCountsAndItsClockUnwraps) {
  LineParser p{LineOptions{}};
  const Fed f = feed(p, {"booting",
                         "# gyrocal-stream/1 sensor=MPU-6050 lsb_per_dps=65.5 lsb_per_g=8192 odr_hz=1000 "
                         "temp_lsb_per_c=340 temp_offset_c=36.53",
                         "4294967000,7,131,-655,0,8192,0,-8192,340", "704,8,0,0,0,0,0,0,0", "704,9,1,2,x,4,5,6,7"});
  EXPECT_EQ(p.format(), StreamFormat::gyrocal);
  ASSERT_EQ(f.samples.size(), 2u);
  EXPECT_EQ(f.kinds[1], LineKind::header);
  EXPECT_EQ(f.kinds[4], LineKind::corrupt);
  EXPECT_DOUBLE_EQ(f.samples[0].gyro_dps[0], 2.0);
  EXPECT_DOUBLE_EQ(f.samples[0].gyro_dps[1], -10.0);
  EXPECT_DOUBLE_EQ(f.samples[0].accel_mps2[0], kStandardGravity);
  EXPECT_DOUBLE_EQ(f.samples[0].accel_mps2[2], -kStandardGravity);
  EXPECT_NEAR(f.samples[0].temp_c, 37.53, 1e-12);
  EXPECT_EQ(f.samples[0].seq, 7);
  // micros() wrapped: 1000 us later, not 4295 s earlier
  EXPECT_NEAR(f.samples[1].t_s - f.samples[0].t_s, 0.001, 1e-9);
  EXPECT_DOUBLE_EQ(p.declared_rate_hz(), 1000);
  EXPECT_EQ(p.banner_lines(), 1u);
  EXPECT_EQ(p.corrupt_lines(), 1u);
  test::expect_error([] { parse_one("# gyrocal-stream/2 lsb_per_dps=131"); }, {"version '2'", "version 1"});
}

TEST(Lines, ASequenceNumberThatIsNoCounterMakesTheLineCorrupt) {
  LineParser p{LineOptions{}};
  const Fed f = feed(p, {"# gyrocal-stream/1 lsb_per_dps=131 lsb_per_g=16384",
                         "1000,9223372036854775807,0,0,0,0,0,0,0",  // 2^63 - 1: still a counter
                         "2000,9223372036854775808,0,0,0,0,0,0,0",  // past 64 bits
                         "3000,90070000000000000000000000000000000000000000,0,0,0,0,0,0,0", "4000,-3,0,0,0,0,0,0,0",
                         "5000,+12,0,0,0,0,0,0,0"});
  ASSERT_EQ(f.samples.size(), 2u);
  EXPECT_EQ(f.samples[0].seq, 9223372036854775807);
  EXPECT_EQ(f.samples[1].seq, 12);
  EXPECT_EQ(f.kinds[2], LineKind::corrupt);
  EXPECT_EQ(f.kinds[3], LineKind::corrupt);
  EXPECT_EQ(f.kinds[4], LineKind::corrupt);
  EXPECT_EQ(p.corrupt_lines(), 3u);
}

TEST(Lines, I2cdevlibAndTomisuarezAreCountsInTheirOrder) {
  LineParser i2c{counts()};
  const Fed a = feed(i2c, {"Initializing I2C devices...", "Testing device connections...",
                           "MPU6050 connection successful", "a/g:\t-1638\t0\t16384\t131\t-262\t13", "a/g:\t1\t2"});
  EXPECT_EQ(i2c.format(), StreamFormat::i2cdevlib);
  ASSERT_EQ(a.samples.size(), 1u);
  EXPECT_NEAR(a.samples[0].accel_mps2[0], -0.1 * kStandardGravity, 1e-3);
  EXPECT_DOUBLE_EQ(a.samples[0].gyro_dps[0], 1.0);
  EXPECT_DOUBLE_EQ(a.samples[0].gyro_dps[1], -2.0);
  EXPECT_FALSE(std::isfinite(a.samples[0].t_s));
  EXPECT_EQ(i2c.banner_lines(), 3u);
  EXPECT_EQ(i2c.corrupt_lines(), 1u);

  LineParser tomi{counts()};
  const Fed b = feed(tomi, {"Initializing MPU...", "Fs: 100", "Getting raw data...", "-1638,0,16384,131,-262,13",
                            "-1638,0,16384,131,-262", "Getting raw data..."});
  EXPECT_EQ(tomi.format(), StreamFormat::tomisuarez);
  ASSERT_EQ(b.samples.size(), 1u);
  EXPECT_DOUBLE_EQ(b.samples[0].gyro_dps[1], -2.0);
  EXPECT_DOUBLE_EQ(tomi.declared_rate_hz(), 100);
  EXPECT_EQ(tomi.corrupt_lines(), 1u);
  EXPECT_EQ(tomi.banner_lines(), 4u);
  // Counts without their scales: refused when the lines show them, naming the flags.
  test::expect_error([] { parse_one("a/g:\t1\t2\t3\t4\t5\t6"); }, {"raw counts", "--lsb-per-dps", "--accel-lsb-per-g"},
                     ErrorKind::usage);
}

TEST(Lines, AdafruitKeyValueLinesAreRadiansPerSecondAndMetresPerSecondSquared) {
  LineParser p{LineOptions{}};
  const Fed f = feed(p, {"Adafruit MPU6050 test!", "MPU6050 Found!",
                         "AccelX:0.10,AccelY:-0.20,AccelZ:9.81, GyroX:0.01,GyroY:-0.02,GyroZ:0.00, Temp:24.5",
                         "AccelX: 0.11, AccelY: -0.19, AccelZ: 9.80, GyroX: 0.02, GyroY: -0.01, GyroZ: 0.01",
                         "AccelX:0.10,AccelY:-0.20,AccelZ:9.81, GyroX:0.01,GyroY:oops,GyroZ:0.00"});
  EXPECT_EQ(p.format(), StreamFormat::adafruit);
  ASSERT_EQ(f.samples.size(), 2u);
  EXPECT_NEAR(f.samples[0].gyro_dps[0], 0.01 * kDegPerRad, 1e-12);
  EXPECT_NEAR(f.samples[0].accel_mps2[2], 9.81, 1e-12);
  EXPECT_NEAR(f.samples[0].temp_c, 24.5, 1e-12);
  EXPECT_FALSE(std::isfinite(f.samples[1].temp_c));
  EXPECT_NEAR(f.samples[1].gyro_dps[1], -0.01 * kDegPerRad, 1e-12);
  EXPECT_EQ(p.corrupt_lines(), 1u);
  EXPECT_EQ(p.banner_lines(), 2u);
}

TEST(Lines, SparkFunBracketsCarryTheirOwnUnits) {
  LineParser p{LineOptions{}};
  const Fed f = feed(p, {"ICM-20948 Example1_Basics", "Initialization of the sensor returned: All is well.",
                         "Scaled. Acc (mg) [  00012.50,  -00500.00,  01000.00 ], Gyr (DPS) [  00001.50,  -00002.00,  "
                         "00000.25 ], Mag (uT) [  00010.00,  00020.00, -00030.00 ], Tmp (C) [  00025.75 ]",
                         "Scaled. Acc (mg) [ 1, 2, 3 ], Gyr (DPS) [ 1, 2 ]"});
  EXPECT_EQ(p.format(), StreamFormat::sparkfun);
  ASSERT_EQ(f.samples.size(), 1u);
  EXPECT_DOUBLE_EQ(f.samples[0].gyro_dps[0], 1.5);
  EXPECT_DOUBLE_EQ(f.samples[0].gyro_dps[2], 0.25);
  EXPECT_NEAR(f.samples[0].accel_mps2[1], -0.5 * kStandardGravity, 1e-12);
  EXPECT_DOUBLE_EQ(f.samples[0].temp_c, 25.75);
  EXPECT_EQ(p.corrupt_lines(), 1u);
}

TEST(Lines, CsvByItsHeaderOrByColumnsAndNumbersWithoutEitherAreNotGuessed) {
  LineParser header{LineOptions{}};
  const Fed a = feed(header, {"t,gx,gy,gz,temp", "0.01,1.5,-2,0.25,30.5", "0.02,1.5,-2", "0.03,1.5,-2,0.25,30.75"});
  EXPECT_EQ(header.format(), StreamFormat::csv);
  ASSERT_EQ(a.samples.size(), 2u);
  EXPECT_DOUBLE_EQ(a.samples[1].t_s, 0.03);
  EXPECT_DOUBLE_EQ(a.samples[1].temp_c, 30.75);
  EXPECT_FALSE(a.samples[1].has_accel);
  EXPECT_EQ(header.corrupt_lines(), 1u);

  LineOptions o = counts();
  o.columns = {"temp", "ax", "ay", "az", "gx", "gy", "gz"};
  o.temp_lsb_per_c = 340;
  o.temp_offset_c = 36.53;
  LineParser named{o};
  const Fed b = feed(named, {"hello", "-340,0,0,16384,262,0,-131"});
  ASSERT_EQ(b.samples.size(), 1u);
  EXPECT_NEAR(b.samples[0].temp_c, 35.53, 1e-12);
  EXPECT_DOUBLE_EQ(b.samples[0].gyro_dps[0], 2.0);
  EXPECT_DOUBLE_EQ(b.samples[0].accel_mps2[2], kStandardGravity);

  // Seven numbers and no names: counted, never read as a sample.
  LineParser unnamed{LineOptions{}};
  const Fed c = feed(unnamed, {"1,2,3,4,5,6,7", "1,2,3,4,5,6,7"});
  EXPECT_TRUE(c.samples.empty());
  EXPECT_EQ(unnamed.numeric_lines_without_columns(), 2u);
  test::expect_error(
      [] {
        LineOptions bad;
        bad.columns = {"gx", "gy", "gq"};
        LineParser q{bad};
      },
      {"--columns", "gq"}, ErrorKind::usage);
}

TEST(Lines, ANamedFormatReadsOnlyItsOwnLines) {
  LineOptions o;
  o.format = StreamFormat::adafruit;
  LineParser p{o};
  const Fed f = feed(p, {"# gyrocal-stream/1 lsb_per_dps=131", "1,2,3,4,5,6", "GyroX:0,GyroY:0,GyroZ:1"});
  ASSERT_EQ(f.samples.size(), 1u);
  EXPECT_EQ(f.kinds[0], LineKind::banner);
  EXPECT_EQ(f.kinds[1], LineKind::banner);
  // A number its unit's scale takes beyond a double is corrupt, not an infinite rate.
  EXPECT_EQ(feed(p, {"GyroX:1e308,GyroY:0,GyroZ:0"}).kinds[0], LineKind::corrupt);
  // gyrocal's stream named, its samples before any header: its scales are needed.
  LineOptions named;
  named.format = StreamFormat::gyrocal;
  LineParser q{named};
  test::expect_error([&] { feed(q, {"704,8,0,0,0,0,0,0,0"}); }, {"gyrocal stream", "--lsb-per-dps"}, ErrorKind::usage);
}

// An IIO device's layout from its sysfs attributes, and a scan decoded as the kernel packs it:
// big-endian 12-bit channels shifted in 16 bits, a per-axis scale over the shared one, an offset
// before the scale, the u32 temperature aligned at 4 bytes, the timestamp at 8.
TEST(Iio, TheKernelsScanLayoutAndTypesAreRead) {
  const std::filesystem::path dir = test::temp_dir("iio") / "iio:device1";
  std::filesystem::create_directories(dir / "scan_elements");
  const auto put = [&](const std::string& name, const std::string& text) { std::ofstream(dir / name) << text << "\n"; };
  const char* gyro[] = {"anglvel_x", "anglvel_y", "anglvel_z"};
  for (int i = 0; i < 3; ++i) {
    put(std::string("scan_elements/in_") + gyro[i] + "_en", "1");
    put(std::string("scan_elements/in_") + gyro[i] + "_index", std::to_string(i));
    put(std::string("scan_elements/in_") + gyro[i] + "_type", "be:s12/16>>4");
  }
  put("scan_elements/in_temp_en", "1");
  put("scan_elements/in_temp_index", "3");
  put("scan_elements/in_temp_type", "le:u32/32>>0");
  put("scan_elements/in_timestamp_en", "1");
  put("scan_elements/in_timestamp_index", "4");
  put("scan_elements/in_timestamp_type", "le:s64/64>>0");
  put("in_anglvel_scale", "0.001");
  put("in_anglvel_z_scale", "0.002");
  put("in_anglvel_offset", "10");
  put("in_temp_scale", "0.5");
  const IioLayout l = read_iio_layout(dir.string(), false);
  ASSERT_EQ(l.channels.size(), 5u);
  EXPECT_EQ(l.channels[3].at, 8u);  // after three 2-byte channels, at a multiple of 4
  EXPECT_EQ(l.channels[4].at, 16u);
  EXPECT_EQ(l.scan_bytes, 24u);
  EXPECT_FALSE(l.has_accel);
  unsigned char scan[24] = {};
  // x = -3 and y = 2047 as 12 bits shifted left by 4, big-endian; z = 100
  scan[0] = 0xFF, scan[1] = 0xD0, scan[2] = 0x7F, scan[3] = 0xF0, scan[4] = 0x06, scan[5] = 0x40;
  scan[8] = 50;  // 50 * 0.5 milli deg C
  const std::int64_t ns = 1234567890123;
  for (int b = 0; b < 8; ++b) scan[16 + b] = static_cast<unsigned char>((ns >> (8 * b)) & 0xFF);
  const LiveSample s = decode_iio_scan(l, scan);
  EXPECT_NEAR(s.gyro_dps[0], (-3 + 10) * 0.001 * 180 / kPi, 1e-12);
  EXPECT_NEAR(s.gyro_dps[1], (2047 + 10) * 0.001 * 180 / kPi, 1e-12);
  EXPECT_NEAR(s.gyro_dps[2], (100 + 10) * 0.002 * 180 / kPi, 1e-12);
  EXPECT_NEAR(s.temp_c, 0.025, 1e-15);
  EXPECT_NEAR(s.t_s, 1234.567890123, 1e-9);
  // A type that is not one, and a device without its three gyro channels, are refused by name.
  put("scan_elements/in_temp_type", "le:u33/32>>0");
  test::expect_error([&] { read_iio_layout(dir.string(), false); }, {"in_temp_type", "not an IIO scan type"});
  put("scan_elements/in_temp_type", "le:u32/32>>0");
  // An index that places no channel (absent, negative, a fraction, past any device's count).
  for (const char* index : {"", "-1", "2.5", "1e20"}) {
    put("scan_elements/in_temp_index", index);
    test::expect_error([&] { read_iio_layout(dir.string(), false); }, {"in_temp_index", "not a channel index"});
  }
  put("scan_elements/in_temp_index", "3");
  EXPECT_EQ(read_iio_layout(dir.string(), false).channels.size(), 5u);
  put("scan_elements/in_anglvel_y_en", "0");
  test::expect_error([&] { read_iio_layout(dir.string(), false); }, {"2 of the gyro channels"});
}

}  // namespace
}  // namespace gyrocal
