// The binary log readers: the real files of ../shared/logformats/ (the permissive ones copied to
// tests/data/logformats/) against their listed decoded values, and files of each format written
// here for what the real ones do not cover.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <regex>

#include "gyrocal/core/units.hpp"
#include "gyrocal/log/log.hpp"

#include "log/binary_internal.hpp"
#include "support/helpers.hpp"
#include "support/log_writers.hpp"

namespace gyrocal {
namespace {

namespace fs = std::filesystem;
using test::ImuSample;

constexpr double kDegPerRad = 180.0 / kPi;
const char* const kAccel[3] = {"ax", "ay", "az"};

std::string data_file(const std::string& rel) { return test::source_dir() + "/tests/data/logformats/" + rel; }
// A file of ../shared/logformats/, or "" when the folder is not beside the project.
std::string shared_file(const std::string& rel) {
  const fs::path p = fs::path(test::source_dir()) / ".." / "shared" / "logformats" / rel;
  return fs::exists(p) ? p.string() : std::string();
}

struct Read {
  RateLog log;
  std::vector<std::string> notices;
  bool noticed(const std::string& part) const {
    for (const auto& n : notices)
      if (n.find(part) != std::string::npos) return true;
    return false;
  }
};

Read read(const std::string& path, const std::string& topic = "", int instance = -1) {
  Read r;
  LogReadOptions o;
  o.topic = topic;
  o.instance = instance;
  o.notice = [&r](const std::string& m) { r.notices.push_back(m); };
  r.log = read_log(path, o);
  return r;
}

// The float32 rad/s value, as the reader gives it in deg/s.
double dps(double rad_s) { return rad_s * kDegPerRad; }

std::string write_temp(const std::string& name, const std::string& bytes) {
  const fs::path p = test::temp_dir("binlog-" + name) / name;
  test::write_file(p, bytes);
  return p.string();
}

void expect_samples(const RateLog& log,
                    const std::vector<ImuSample>& s,
                    std::size_t n,
                    bool accel,
                    double clock_offset_us = 0,
                    double tolerance = 1e-12) {
  ASSERT_EQ(log.rows(), n);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(log.t_s()[i], (static_cast<double>(s[i].t_us) + clock_offset_us) / 1e6, 1e-9) << i;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(log.raw_dps(k)[i], dps(s[i].gyro_rad_s[k]), tolerance) << i;
    if (accel) {
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(log.column(kAccel[k])[i], s[i].accel_m_s2[k], 1e-6);
    }
  }
}

// Real files -----------------------------------------------------------------------------------

TEST(BinaryLogs, RealULogSensorGyroIsTheDefaultWithItsThreeInstances) {
  const std::string path = data_file("ulog/pyulog__sample_log_small.ulg");
  const Read r = read(path);
  ASSERT_EQ(r.log.rows(), 6u);
  EXPECT_EQ(r.log.names, (std::vector<std::string>{"t", "gx", "gy", "gz", "ax", "ay", "az", "temp"}));
  EXPECT_TRUE(r.noticed("ax,ay,az (m/s^2) from sensor_accel instance 0"));
  for (std::size_t i = 0; i < 6; ++i) {  // the board at rest: gravity
    const double g = std::hypot(r.log.column("ax")[i], r.log.column("ay")[i], r.log.column("az")[i]);
    EXPECT_GT(g, 9.5);
    EXPECT_LT(g, 10.1);
  }
  EXPECT_DOUBLE_EQ(r.log.t_s()[0], 21.311647);  // timestamp_sample, the sensor's clock
  EXPECT_DOUBLE_EQ(r.log.raw_dps(0)[0], dps(-0.04130320996046066));
  EXPECT_DOUBLE_EQ(r.log.raw_dps(1)[0], dps(0.008715800009667873));
  EXPECT_DOUBLE_EQ(r.log.raw_dps(2)[0], dps(0.029149509966373444));
  EXPECT_DOUBLE_EQ(r.log.column("temp")[0], 40.02537155151367);
  EXPECT_DOUBLE_EQ(r.log.raw_dps(0)[1], dps(-0.03946320712566376));
  EXPECT_DOUBLE_EQ(r.log.raw_dps(2)[2], dps(0.033999692648649216));
  EXPECT_TRUE(r.noticed("reading sensor_gyro instance 0"));
  EXPECT_TRUE(r.noticed("also in the log: sensor_combined (processed)"));
  EXPECT_TRUE(r.noticed("1 dropouts"));
  EXPECT_TRUE(r.noticed("its instances: 0 (6 messages), 1 (6 messages), 2 (6 messages)"));
  const Read one = read(path, "", 1), two = read(path, "sensor_gyro", 2);
  EXPECT_DOUBLE_EQ(one.log.raw_dps(0)[0], dps(0.017656758427619934));
  EXPECT_DOUBLE_EQ(one.log.raw_dps(1)[0], dps(-0.0004261057765688747));
  EXPECT_DOUBLE_EQ(one.log.column("temp")[0], 28.246023178100586);
  EXPECT_DOUBLE_EQ(two.log.raw_dps(1)[0], dps(-0.020728271454572678));
  EXPECT_DOUBLE_EQ(two.log.column("temp")[0], 29.62611198425293);
  test::expect_error([&] { read(path, "", 5); }, {"no sensor_gyro instance 5", "its instances: 0 (6 messages)"});
}

TEST(BinaryLogs, RealULogProcessedTopicsAreReadWithAWarning) {
  const std::string path = data_file("ulog/pyulog__sample_log_small.ulg");
  const Read c = read(path, "sensor_combined");
  ASSERT_EQ(c.log.rows(), 1298u);
  EXPECT_EQ(c.log.names, (std::vector<std::string>{"t", "gx", "gy", "gz", "ax", "ay", "az"}));
  const double t[3] = {20.326716, 20.488019, 20.492907};
  const double g[3][3] = {{0.002968383487313986, 0.003646239871159196, 0.0009424961172044277},
                          {0.0015724377008154988, 0.0012462260201573372, 0.002898464212194085},
                          {0.0034213480539619923, 0.0015138390008360147, 0.0010593823390081525}};
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(c.log.t_s()[static_cast<std::size_t>(i)], t[i]);
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(c.log.raw_dps(k)[static_cast<std::size_t>(i)], dps(g[i][k]));
  }
  EXPECT_NEAR(c.log.t_s().back() - c.log.t_s().front(), 6.496152, 1e-9);
  EXPECT_TRUE(c.noticed("warning: sensor_combined is calibrated"));
  // vehicle_imu: delta angles over their interval.
  const Read v = read(path, "vehicle_imu");
  ASSERT_EQ(v.log.rows(), 12u);
  EXPECT_DOUBLE_EQ(v.log.raw_dps(0)[0], dps(static_cast<double>(3.551289046299644e-05f) / 4930e-6));
  EXPECT_DOUBLE_EQ(v.log.raw_dps(2)[0], dps(static_cast<double>(-1.6134612224050215e-06f) / 4930e-6));
  EXPECT_EQ(read(path, "vehicle_angular_velocity").log.rows(), 1812u);
  test::expect_error([&] { read(path, "sensor_mag"); }, {"--topic sensor_mag", "expected one of sensor_gyro"});
}

TEST(BinaryLogs, RealULogFromPx4OneSixWithAppendedData) {
  const std::string path = data_file("ulog/pyulog__sample_appended_multiple.ulg");
  // No raw topic is logged: refused, naming the processed one there is.
  test::expect_error([&] { read(path); }, {"no sensor_gyro instance 0 data", "sensor_combined (2373 messages"});
  const Read c = read(path, "sensor_combined");
  ASSERT_EQ(c.log.rows(), 2373u);
  EXPECT_DOUBLE_EQ(c.log.t_s()[0], 12.262822);
  EXPECT_DOUBLE_EQ(c.log.t_s()[2], 12.282822);
  EXPECT_DOUBLE_EQ(c.log.raw_dps(0)[0], dps(0.0032860368955880404));
  EXPECT_DOUBLE_EQ(c.log.raw_dps(1)[1], dps(0.010173491202294827));
  EXPECT_DOUBLE_EQ(c.log.raw_dps(2)[2], dps(0.004053723067045212));
  EXPECT_DOUBLE_EQ(c.log.t_s().back(), 21.880422);
}

TEST(BinaryLogs, RealDataFlashMatchesMavlogdumpForEveryImuRecord) {
  const std::string path = shared_file("ardupilot_dataflash/pymavlink__test.BIN");
  if (path.empty())
    GTEST_SKIP() << "../shared/logformats/ardupilot_dataflash/ is not beside the project (LGPL-3.0 "
                    "data, not copied into tests/data)";
  const Read imu = read(path), imu2 = read(path, "", 1), by_name = read(path, "IMU2");
  ASSERT_EQ(imu.log.rows(), 45u);
  ASSERT_EQ(imu2.log.rows(), 45u);
  EXPECT_EQ(by_name.log.columns, imu2.log.columns);
  EXPECT_TRUE(imu.noticed("warning: the log ends at byte offset 65536"));
  // Every IMU and IMU2 record against pymavlink's dump beside the log.
  std::ifstream dump(path + ".py3.dumped");
  const std::regex line(R"((IMU2?) \{TimeUS : (\d+), GyrX : ([^,]+), GyrY : ([^,]+), GyrZ : ([^,]+), AccX : ([^,]+), )"
                        R"(AccY : ([^,]+), AccZ : ([^,]+), EG : \d+, EA : \d+, T : ([^,]+),)");
  std::string text;
  std::size_t rows[2] = {0, 0};
  while (std::getline(dump, text)) {
    std::smatch m;
    if (!std::regex_search(text, m, line)) continue;
    const int k = m[1] == "IMU" ? 0 : 1;
    const RateLog& log = k == 0 ? imu.log : imu2.log;
    const std::size_t r = rows[k]++;
    ASSERT_LT(r, log.rows());
    EXPECT_DOUBLE_EQ(log.t_s()[r], std::stod(m[2]) / 1e6);
    for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(log.raw_dps(a)[r], dps(std::stod(m[3 + a]))) << r;
    EXPECT_DOUBLE_EQ(log.column("ax")[r], std::stod(m[6]));
    EXPECT_DOUBLE_EQ(log.column("az")[r], std::stod(m[8]));
    EXPECT_DOUBLE_EQ(log.column("temp")[r], std::stod(m[9]));
  }
  EXPECT_EQ(rows[0], 45u);
  EXPECT_EQ(rows[1], 45u);
  test::expect_error([&] { read(path, "IMU3"); }, {"no IMU3 instance 2 records", "IMU (45 records)"});
}

TEST(BinaryLogs, RealRos1BagFromAnXsensImu) {
  const std::string path = shared_file("rosbag1/plotjuggler__tilt_laser.bag");
  if (path.empty()) GTEST_SKIP() << "../shared/logformats/rosbag1/ is not beside the project (MPL-2.0 data)";
  const Read r = read(path);
  ASSERT_EQ(r.log.rows(), 356u);
  EXPECT_DOUBLE_EQ(r.log.t_s()[0], 1326899528.0 + 368658417e-9);
  EXPECT_DOUBLE_EQ(r.log.t_s()[2], 1326899528.0 + 468996817e-9);
  EXPECT_DOUBLE_EQ(r.log.raw_dps(0)[0], dps(-0.003759622573852539));
  EXPECT_DOUBLE_EQ(r.log.raw_dps(1)[1], dps(-0.008333500474691391));
  EXPECT_DOUBLE_EQ(r.log.raw_dps(2)[2], dps(0.010486726649105549));
  EXPECT_NEAR(r.log.t_s().back() - r.log.t_s().front(), 17.749, 0.001);
  EXPECT_TRUE(r.noticed("reading /imu_data"));
  test::expect_error([&] { read(path, "/scan"); }, {"--topic /scan", "expected sensor_msgs/Imu", "/imu_data"});
  test::expect_error([&] { read(path, "/imu"); }, {"--topic /imu: no such topic", "/imu_data (356 messages)"});
}

TEST(BinaryLogs, RealRosbag2SqliteIsReadImmutablyAsAFileOrAFolder) {
  const std::string folder = shared_file("rosbag2_sqlite3/plotjuggler__rosbag2_test/rosbag2_test");
  if (folder.empty()) GTEST_SKIP() << "../shared/logformats/rosbag2_sqlite3/ is not beside the project (MPL-2.0 data)";
  // A copy, to see that nothing appears beside it (the database is in WAL mode).
  const fs::path dir = test::temp_dir("rosbag2-real");
  fs::copy(folder, dir / "bag");
  const std::string db = (dir / "bag" / "rosbag2_test_0.db3").string();
  const Read r = read(db);
  ASSERT_EQ(r.log.rows(), 1565u);
  EXPECT_DOUBLE_EQ(r.log.t_s()[0], 1588512872.0 + 784906481e-9);
  EXPECT_DOUBLE_EQ(r.log.t_s()[1], 1588512872.0 + 824978395e-9);
  EXPECT_DOUBLE_EQ(r.log.raw_dps(0)[0], dps(131.0));
  EXPECT_DOUBLE_EQ(r.log.raw_dps(2)[1564], dps(133.0));
  EXPECT_DOUBLE_EQ(r.log.column("ay")[7], 152.0);
  const Read f = read((dir / "bag").string());
  EXPECT_EQ(f.log.columns, r.log.columns);
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir / "bag")) files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"metadata.yaml", "rosbag2_test_0.db3"}));
  test::expect_error([&] { read(db, "/pose"); },
                     {"--topic /pose", "geometry_msgs/msg/PoseStamped", "expected sensor_msgs/msg/Imu"});
}

TEST(BinaryLogs, RealMcapWithoutImuNamesItsTopics) {
  test::expect_error([&] { read(data_file("mcap/cdr_test_0.mcap")); },
                     {"no sensor_msgs/msg/Imu topic", "/test_topic (test_msgs/msg/BasicTypes)", "/array_topic"});
}

// Files written here ---------------------------------------------------------------------------

TEST(BinaryLogs, ULogInstancesFifoAndAppendedData) {
  const auto s = test::imu_samples(40);
  test::ULogOptions o;
  o.instances = 3;
  const std::string path = write_temp("multi.ulg", test::ulog_file(s, o));
  const Read r0 = read(path);
  expect_samples(r0.log, s, 40, false, 0, 1e-4 * kDegPerRad);
  // Each gyro sample carries the latest accelerometer sample: the previous one, which the writer
  // puts after it; the first waits for its own.
  for (std::size_t i = 0; i < 40; ++i)
    EXPECT_EQ(r0.log.column("az")[i], static_cast<double>(static_cast<float>(s[i == 0 ? 0 : i - 1].accel_m_s2[2])));
  const Read r = read(path, "", 2);
  EXPECT_NEAR(r.log.raw_dps(0)[0], dps(static_cast<float>(s[0].gyro_rad_s[0] + 2)), 1e-12);
  const Read c = read(path, "sensor_combined");
  EXPECT_EQ(c.log.rows(), 80u);
  EXPECT_NEAR(c.log.column("az")[1], s[0].accel_m_s2[2], 1e-6);
  o.instances = 1;
  o.accel = false;
  EXPECT_EQ(read(write_temp("noaccel.ulg", test::ulog_file(s, o))).log.names,
            (std::vector<std::string>{"t", "gx", "gy", "gz", "temp"}));
  o.fifo = true;
  o.appended = true;
  const Read fifo = read(write_temp("fifo.ulg", test::ulog_file(s, o)));
  EXPECT_TRUE(fifo.noticed("reading sensor_gyro_fifo"));
  ASSERT_EQ(fifo.log.rows(), 40u);
  for (std::size_t i = 0; i < 40; ++i) {
    EXPECT_NEAR(fifo.log.t_s()[i], static_cast<double>(s[i].t_us) / 1e6, 1e-9);
    EXPECT_NEAR(fifo.log.raw_dps(1)[i],
                dps(static_cast<double>(0.001f) * static_cast<double>(std::lround(s[i].gyro_rad_s[1] * 1000))), 1e-9);
  }
}

TEST(BinaryLogs, ULogCutAtEveryByteReadsTheWholeMessagesBeforeTheCut) {
  const auto s = test::imu_samples(12);
  test::ULogOptions o;
  o.combined = false;
  o.accel = false;
  std::vector<std::size_t> ends;
  const std::string full = test::ulog_file(s, o, &ends);
  const std::size_t data_start = ends.front();
  for (std::size_t cut = data_start; cut < full.size(); ++cut) {
    const std::string path = write_temp("cut.ulg", full.substr(0, cut));
    const std::size_t whole =
        static_cast<std::size_t>(std::upper_bound(ends.begin(), ends.end(), cut) - ends.begin()) - 1;
    if (whole == 0) {
      test::expect_error([&] { read(path); }, {"no sensor_gyro instance 0 data"});
      continue;
    }
    const Read r = read(path);
    ASSERT_EQ(r.log.rows(), whole) << cut;
    EXPECT_EQ(r.noticed("warning: the log ends at byte offset"), cut != ends[whole]) << cut;
  }
  // Damage: an unknown message type, and data for a msg_id never subscribed.
  std::string bad = full;
  bad[ends[3] + 2] = 'Z';
  test::expect_error([&] { read(write_temp("bad.ulg", bad)); },
                     {fmt::format("byte offset {}", ends[3]), "unknown message type 'Z'"});
  bad = full;
  bad[ends[3] + 3] = 9;
  test::expect_error([&] { read(write_temp("bad.ulg", bad)); }, {"data for msg_id 9, which no 'A' message subscribed"});
}

TEST(BinaryLogs, DataFlashWithInstancesUnitsAndCuts) {
  const auto s = test::imu_samples(30);
  std::vector<std::size_t> ends;
  const std::string full = test::dataflash_file(s, 2, true, &ends);
  const std::string path = write_temp("log.bin", full);
  const Read r0 = read(path), r1 = read(path, "IMU", 1);
  expect_samples(r0.log, s, 30, true, 0, 1e-4 * kDegPerRad);
  EXPECT_NEAR(r1.log.raw_dps(2)[3], dps(static_cast<float>(s[3].gyro_rad_s[2] + 1)), 1e-12);
  EXPECT_FALSE(r0.noticed("no FMTU"));
  test::expect_error([&] { read(write_temp("deg.bin", test::dataflash_file(s, 1, true, nullptr, "deg/s"))); },
                     {"GyrX is in 'deg/s' by its FMTU and UNIT records: expected rad/s"});
  for (std::size_t k = 1; k + 1 < ends.size(); k += 7) {
    const Read cut = read(write_temp("cut.bin", full.substr(0, ends[k] + 20)));
    EXPECT_EQ(cut.log.rows(), (k + 1) / 2);
    EXPECT_TRUE(cut.noticed("warning: the log ends at byte offset"));
  }
  // A stretch of erased flash between records is skipped with a warning.
  std::string gap = full.substr(0, ends[10]) + std::string(100, '\xff') + full.substr(ends[10]);
  const Read g = read(write_temp("gap.bin", gap));
  EXPECT_EQ(g.log.rows(), 30u);
  EXPECT_TRUE(g.noticed(fmt::format("skipped 100 bytes that are not records, the first at byte offset {}", ends[10])));
  std::string undefined = full;
  undefined[ends[4] + 2] = 77;
  test::expect_error([&] { read(write_temp("undef.bin", undefined)); },
                     {fmt::format("byte offset {}", ends[4]), "type 77, which no FMT record before it defines"});
}

TEST(BinaryLogs, Ros1BagsUncompressedBz2Lz4WithAndWithoutIndex) {
  const auto s = test::imu_samples(300);
  for (const char* compression : {"none", "bz2", "lz4"})
    for (bool index : {true, false}) {
      test::BagOptions o;
      o.compression = compression;
      o.index = index;
      const Read r = read(write_temp("b.bag", test::rosbag1_file(s, o)));
      SCOPED_TRACE(std::string(compression) + (index ? " indexed" : " unindexed"));
      expect_samples(r.log, s, 300, true);
      EXPECT_TRUE(r.noticed("reading /imu/data_raw"));
      EXPECT_EQ(r.noticed("the bag has no index"), !index);
    }
  test::BagOptions o;
  o.compression = "bz2";
  std::string bag = test::rosbag1_file(s, o);
  const std::size_t chunk = bag.find("compression=bz2");
  const std::size_t damage = bag.find("BZh", chunk) + 40;
  bag[damage] = static_cast<char>(bag[damage] ^ 0x55);
  test::expect_error([&] { read(write_temp("bad.bag", bag)); }, {"byte offset", "corrupt bz2 chunk"});
  // A rate that is finite in rad/s but not in deg/s is refused, naming the message.
  auto wild = s;
  wild[7].gyro_rad_s[2] = -1e307;
  test::expect_error([&] { read(write_temp("wild.bag", test::rosbag1_file(wild))); },
                     {"(an Imu message)", "gz: expected a finite rate, found -1e+307 rad/s"});
  // A chunk that claims more than it holds, or holds more than it claims.
  for (const char* compression : {"bz2", "lz4"}) {
    o.compression = compression;
    std::string lie = test::rosbag1_file(s, o);
    const std::size_t at = lie.find("size=", lie.find(std::string("compression=") + compression)) + 5;
    std::uint32_t claimed = 0;
    std::memcpy(&claimed, lie.data() + at, 4);
    for (const std::uint32_t wrong : {claimed - 100, claimed + 100, 500000000u}) {
      std::memcpy(lie.data() + at, &wrong, 4);
      test::expect_error([&] { read(write_temp("lie.bag", lie)); }, {fmt::format("corrupt {} chunk", compression),
                                                                     fmt::format("of the {} it should hold", wrong)});
    }
  }
  // A recording cut inside its last, uncompressed chunk keeps that chunk's whole messages.
  o.compression = "none";
  o.index = false;
  const std::string whole = test::rosbag1_file(s, o);
  const Read cut = read(write_temp("cut.bag", whole.substr(0, whole.size() - 1000)));
  EXPECT_GT(cut.log.rows(), 290u);
  EXPECT_LT(cut.log.rows(), 300u);
  EXPECT_TRUE(cut.noticed("warning: the bag ends at byte offset"));
}

TEST(BinaryLogs, McapZstdLz4UncompressedWithAndWithoutSummaryAndBigEndian) {
  const auto s = test::imu_samples(300);
  for (const char* compression : {"", "lz4", "zstd"})
    for (bool summary : {true, false}) {
      test::McapOptions o;
      o.compression = compression;
      o.summary = summary;
      o.big_endian = !summary;
      SCOPED_TRACE(std::string(compression) + (summary ? " with summary" : " without"));
      const Read r = read(write_temp("m.mcap", test::mcap_file(s, o)));
      expect_samples(r.log, s, 300, true);
      EXPECT_EQ(r.noticed("no summary section"), !summary);
    }
  test::McapOptions o;
  o.compression = "zstd";
  std::string m = test::mcap_file(s, o);
  m[200] = static_cast<char>(m[200] ^ 0x20);
  test::expect_error([&] { read(write_temp("bad.mcap", m)); }, {"byte offset", "chunk"});
  o.compression = "";
  m = test::mcap_file(s, o);
  m[300] = static_cast<char>(m[300] ^ 0x01);
  test::expect_error([&] { read(write_temp("crc.mcap", m)); }, {"a corrupt chunk: its records' CRC-32"});
  o.summary = false;
  m = test::mcap_file(s, o);
  const Read cut = read(write_temp("cut.mcap", m.substr(0, m.size() / 2)));
  EXPECT_TRUE(cut.noticed("warning: the file ends at byte offset"));
  EXPECT_EQ(cut.log.rows() % 64, 0u);  // whole chunks
  EXPECT_LT(cut.log.rows(), 300u);
}

TEST(BinaryLogs, Rosbag2SqliteWrittenHereLittleAndBigEndian) {
  const auto s = test::imu_samples(500);
  for (bool big : {false, true}) {
    const fs::path dir = test::temp_dir("rosbag2-written");
    const std::string db = (dir / "bag_0.db3").string();
    test::write_rosbag2_db(db, s, big);
    const Read r = read(db);
    expect_samples(r.log, s, 500, true);
    EXPECT_EQ(read(dir.string()).log.columns, r.log.columns);
  }
}

// Cut at every `step` bytes, a file reads as a prefix of the whole one's rows, growing with the
// cut, or is refused with an Error (too little left to read); never anything else.
void expect_prefixes(const std::string& full, const std::string& name, std::size_t step, std::size_t first = 0) {
  const RateLog whole = read(write_temp(name, full)).log;
  std::size_t last_rows = 0;
  for (std::size_t cut = first; cut < full.size(); cut += step) {
    const std::string path = write_temp(name, full.substr(0, cut));
    RateLog log;
    try {
      log = read(path).log;
    } catch (const Error&) {
      EXPECT_EQ(last_rows, 0u) << "a longer prefix was refused at " << cut;
      continue;
    }
    ASSERT_LE(log.rows(), whole.rows()) << cut;
    ASSERT_GE(log.rows(), last_rows) << cut;
    for (std::size_t c = 0; c < whole.columns.size(); ++c)
      for (std::size_t r = 0; r < log.rows(); ++r) ASSERT_EQ(log.columns[c][r], whole.columns[c][r]) << cut;
    last_rows = log.rows();
  }
  EXPECT_GT(last_rows, whole.rows() / 2);
}

TEST(BinaryLogs, EveryFormatCutAnywhereReadsAPrefix) {
  const auto s = test::imu_samples(120);
  test::BagOptions bag;
  bag.index = false;
  bag.per_chunk = 16;
  expect_prefixes(test::rosbag1_file(s, bag), "cut.bag", 101);
  bag.compression = "lz4";
  expect_prefixes(test::rosbag1_file(s, bag), "cut.bag", 307);
  test::McapOptions mcap;
  mcap.summary = false;
  mcap.per_chunk = 16;
  expect_prefixes(test::mcap_file(s, mcap), "cut.mcap", 97);
  mcap.compression = "zstd";
  expect_prefixes(test::mcap_file(s, mcap), "cut.mcap", 53);
  expect_prefixes(test::dataflash_file(s, 2, true), "cut.bin", 7);
  test::ULogOptions ulog;
  ulog.appended = true;
  expect_prefixes(test::ulog_file(s, ulog), "cut.ulg", 13);
}

TEST(BinaryLogs, Rosbag2SqliteWithSparseIdsIsReadWhole) {
  const auto s = test::imu_samples(300);
  const fs::path dir = test::temp_dir("rosbag2-sparse");
  const std::string db = (dir / "bag_0.db3").string();
  test::write_rosbag2_db(db, s);
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  // Ids spread over the whole positive range, the last at its very end.
  ASSERT_EQ(sqlite3_exec(h,
                         "UPDATE messages SET id = id * 17179869184;"
                         "UPDATE messages SET id = 9223372036854775807 WHERE id = (SELECT max(id) FROM messages);",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  expect_samples(read(db).log, s, 300, true);
}

TEST(BinaryLogs, StreamingGivesTheSameRowsAsTheWholeRead) {
  const auto s = test::imu_samples(80000, 1000);
  test::ULogOptions o;
  const std::string path = write_temp("long.ulg", test::ulog_file(s, o));
  const RateLog whole = read_log(path);
  LogReader reader(path);
  RateLog block;
  std::size_t rows = 0, blocks = 0;
  while (reader.next(block)) {
    for (std::size_t c = 0; c < whole.columns.size(); ++c)
      for (std::size_t r = 0; r < block.rows(); ++r) ASSERT_EQ(block.columns[c][r], whole.columns[c][rows + r]);
    rows += block.rows();
    ++blocks;
  }
  EXPECT_EQ(rows, 80000u);
  EXPECT_GT(blocks, 1u);
  EXPECT_EQ(reader.bytes_read(), reader.file_size());
}

TEST(BinaryLogs, Crc32IsTheBytewiseDefinitionAtEveryLengthAndAlignment) {
  const std::string check = "123456789";  // the check value of CRC-32/ISO-HDLC
  EXPECT_EQ(internal::crc32(reinterpret_cast<const std::uint8_t*>(check.data()), check.size()), 0xCBF43926u);
  std::vector<std::uint8_t> data(5000);
  std::uint32_t v = 12345;
  for (auto& b : data) b = static_cast<std::uint8_t>((v = v * 1103515245u + 12345u) >> 24);
  for (std::size_t offset = 0; offset < 16; offset += 5)
    for (std::size_t n = 0; n + offset <= data.size(); n += n < 300 ? 1 : 97)
      ASSERT_EQ(internal::crc32(data.data() + offset, n, 7), internal::crc32_bytewise(data.data() + offset, n, 7))
          << n << " bytes at " << offset;
}

TEST(BinaryLogs, TheByteCursorStopsAtTheEndAndSaysSo) {
  const std::uint8_t bytes[] = {1, 0, 2, 0, 0, 0, 3, 0, 0, 0, 'a', 'b', 'c', 9};
  internal::ByteCursor r(bytes, sizeof bytes);
  EXPECT_EQ(r.u16(), 1u);
  EXPECT_EQ(r.u32(), 2u);
  EXPECT_EQ(r.string(), "abc");
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.offset(), 13u);
  EXPECT_EQ(r.left(), 1u);
  EXPECT_EQ(r.u16(), 0u);  // one byte left: past the end
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.left(), 0u);
  EXPECT_EQ(r.u8(), 0u);  // and stays there
  EXPECT_FALSE(r.ok());
  internal::ByteCursor s(bytes, sizeof bytes);
  s.u16();
  EXPECT_EQ(s.bytes(100), "");  // a length past the end
  EXPECT_FALSE(s.ok());
}

TEST(BinaryLogs, OneDecompressorForEveryFormatsNames) {
  using internal::Compression;
  EXPECT_EQ(internal::compression_named(""), Compression::none);
  EXPECT_EQ(internal::compression_named("none"), Compression::none);
  EXPECT_EQ(internal::compression_named("bz2"), Compression::bz2);
  EXPECT_EQ(internal::compression_named("lz4"), Compression::lz4);
  EXPECT_EQ(internal::compression_named("zstd"), Compression::zstd);
  EXPECT_FALSE(internal::compression_named("gzip").has_value());
  const std::vector<std::uint8_t> junk(64, 0x5a);
  std::vector<std::uint8_t> out;
  const internal::Where where{"x.bag", 77};
  internal::decompress(Compression::none, junk, junk.size(), out, where);
  EXPECT_EQ(out, junk);
  test::expect_error([&] { internal::decompress(Compression::none, junk, 65, out, where); },
                     {"x.bag: byte offset 77: an uncompressed chunk of 64 bytes that says it holds 65"});
  for (const Compression c : {Compression::bz2, Compression::lz4, Compression::zstd})
    test::expect_error([&] { internal::decompress(c, junk, 1000, out, where); }, {"x.bag: byte offset 77: corrupt "});
  test::expect_error([&] { internal::decompress(Compression::zstd, junk, std::size_t(1) << 40, out, where); },
                     {"byte offset 77", "more than the 512 MiB a chunk may hold"});
  // Each format takes the names its specification gives, and no other.
  const auto s = test::imu_samples(50);
  test::BagOptions bag;
  bag.compression = "zstd";
  test::expect_error([&] { read(write_temp("z.bag", test::rosbag1_file(s, bag))); },
                     {"chunk compression 'zstd': expected none, bz2 or lz4"});
  test::McapOptions mcap;
  for (const char* name : {"bz2", "none"}) {
    mcap.compression = name;
    test::expect_error([&] { read(write_temp("b.mcap", test::mcap_file(s, mcap))); },
                       {fmt::format("chunk compression '{}': expected none, lz4 or zstd", name)});
  }
}

TEST(BinaryLogs, BothPassesOfABagReadItsChunksRecordsAlike) {
  // A bag without its index is read twice (its connections, then its messages): a corrupt record
  // inside a chunk is refused in the same words by either pass.
  const auto s = test::imu_samples(100);
  test::BagOptions o;
  o.compression = "none";
  for (const bool index : {true, false}) {
    o.index = index;
    std::string bag = test::rosbag1_file(s, o);
    // The first record in the first chunk: its header length made too large for the chunk.
    const std::size_t chunk = bag.find("compression=none");
    const std::size_t data = chunk + std::strlen("compression=none") + 13 /* the size field */ + 4 /* data length */;
    std::uint32_t hlen = 0;
    std::memcpy(&hlen, bag.data() + data, 4);
    ASSERT_GT(hlen, 0u);
    ASSERT_LT(hlen, 1000u) << "the chunk's first record starts at " << data;
    const std::uint32_t wrong = 0x7fffffffu;
    std::memcpy(bag.data() + data, &wrong, 4);
    SCOPED_TRACE(index ? "indexed" : "unindexed");
    test::expect_error([&] { read(write_temp("c.bag", bag)); },
                       {"in the chunk, at byte 0 of its", "a record header runs past the end of the chunk"});
  }
}

TEST(BinaryLogs, FormatsAreToldByTheirBytesNotTheirNames) {
  const auto s = test::imu_samples(20);
  EXPECT_EQ(detect_log_format(write_temp("looks.csv", test::ulog_file(s))), LogFormat::ulog);
  EXPECT_EQ(detect_log_format(write_temp("looks.ulg", "t,gx,gy,gz\n0,1,2,3\n")), LogFormat::csv);
  EXPECT_EQ(detect_log_format(write_temp("a.txt", test::mcap_file(s))), LogFormat::mcap);
  EXPECT_EQ(detect_log_format(write_temp("a.db3", test::rosbag1_file(s))), LogFormat::rosbag1);
  EXPECT_EQ(detect_log_format(write_temp("a.log", test::dataflash_file(s))), LogFormat::dataflash);
  EXPECT_EQ(read(write_temp("looks.csv", test::ulog_file(s))).log.rows(), 20u);
  test::expect_error([&] { read(test::temp_dir("empty-folder").string()); },
                     {"a folder without a rosbag2 storage file"});
  LogReadOptions counts;
  counts.gyro_lsb_per_dps = 131;
  test::expect_error([&] { read_log(write_temp("c.ulg", test::ulog_file(s)), counts); },
                     {"--lsb-per-dps and --accel-lsb-per-g are for CSV logs"}, ErrorKind::usage);
}

}  // namespace
}  // namespace gyrocal
