// The binary log readers against crafted files: each case of the second reliability campaign
// (D26 to D39) that a reader got wrong, refused now with the file, the place and the reason.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <thread>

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

void exec(sqlite3* db, const std::string& sql) {
  char* e = nullptr;
  ASSERT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &e), SQLITE_OK) << (e ? e : "") << " in " << sql;
}

// D30: a bag's schema that is not rosbag2's (views, untyped ids) is refused at once, and a value
// of gigabytes is refused before it is allocated.
TEST(HostileLogs, Rosbag2SchemasThatAreNotBagsAreRefusedAtOnce) {
  const auto s = test::imu_samples(20);
  const fs::path dir = test::temp_dir("hostile-db3");
  const std::string topics =
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT, "
      "offered_qos_profiles TEXT); INSERT INTO topics VALUES(1, '/imu', 'sensor_msgs/msg/Imu', 'cdr', '');";
  auto db_with = [&](const std::string& name, const std::string& sql) {
    const std::string path = (dir / name).string();
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    exec(db, topics + sql);
    sqlite3_close(db);
    return path;
  };
  test::expect_error(
      [&] {
        read(db_with("endless.db3",
                     "CREATE VIEW messages AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT x "
                     "AS id, 1 AS topic_id, x AS timestamp, zeroblob(10) AS data FROM c;"));
      },
      {"messages is a view: expected the table of a rosbag2 sqlite3 bag"});
  test::expect_error(
      [&] {
        read(db_with("text.db3",
                     "CREATE TABLE messages(id, topic_id, timestamp, data); INSERT INTO messages VALUES('1', "
                     "1, 6, x'00'), ('9000000', 1, 7, x'00');"));
      },
      {"messages.id is not its INTEGER PRIMARY KEY"});
  test::expect_error(
      [&] {
        read(db_with("blob.db3",
                     "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, "
                     "data BLOB); INSERT INTO messages VALUES(1, 1, 1, zeroblob(2000000));"));
      },
      {"string or blob too big"});
  // S19: a topic named twice is refused, not half read.
  const std::string twice = (dir / "twice.db3").string();
  test::write_rosbag2_db(twice, s);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(twice.c_str(), &db), SQLITE_OK);
  exec(db, "INSERT INTO topics SELECT id + 10, name, type, serialization_format, offered_qos_profiles FROM topics;");
  sqlite3_close(db);
  test::expect_error([&] { read(twice); }, {"appears twice in the topics table"});
}

// D31: messages still in the -wal of a recorder that did not close are read, from a private copy;
// nothing appears beside the bag.
TEST(HostileLogs, Rosbag2MessagesInTheWalAreRead) {
  const auto s = test::imu_samples(300);
  const fs::path dir = test::temp_dir("hostile-wal");
  const std::string rec = (dir / "rec.db3").string();
  test::write_rosbag2_db(rec, s);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(rec.c_str(), &db), SQLITE_OK);
  exec(db,
       "PRAGMA journal_mode=WAL; PRAGMA wal_autocheckpoint=0; CREATE TABLE hold(x); DELETE FROM messages WHERE id > "
       "100;");
  exec(db, "PRAGMA wal_checkpoint(TRUNCATE);");
  // The rest written again, into the -wal only, and the two files copied as a crash leaves them.
  const std::string full = (dir / "full.db3").string();
  test::write_rosbag2_db(full, s);
  exec(db,
       "ATTACH DATABASE '" + full + "' AS f; INSERT INTO messages SELECT * FROM f.messages WHERE id > 100; DETACH f;");
  fs::create_directory(dir / "bag");
  fs::copy_file(rec, dir / "bag" / "b.db3");
  fs::copy_file(rec + "-wal", dir / "bag" / "b.db3-wal");
  sqlite3_close(db);
  const RateLog log = read((dir / "bag" / "b.db3").string());
  EXPECT_EQ(log.rows(), 300u);
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir / "bag")) files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"b.db3", "b.db3-wal"}));
}

// D32: in a whole file, a record whose length runs past the data is corrupt, not a recording cut
// short; so is a record that runs past its chunk anywhere but in a chunk the end of the file cut.
TEST(HostileLogs, CorruptRecordLengthsInWholeFilesAreRefused) {
  const auto s = test::imu_samples(150);
  test::McapOptions mo;
  mo.per_chunk = 50;
  std::string m = test::mcap_file(s, mo);
  std::size_t second = 8, seen = 0;
  while (true) {  // the second chunk record (opcode 0x06)
    std::uint64_t len = 0;
    std::memcpy(&len, m.data() + second + 1, 8);
    if (m[second] == 0x06 && ++seen == 2) break;
    second += 9 + len;
  }
  for (const std::uint64_t wrong : {std::uint64_t(1) << 63, std::uint64_t(1) << 40, std::uint64_t(5000000)}) {
    std::string bad = m;
    std::memcpy(bad.data() + second + 1, &wrong, 8);
    test::expect_error([&] { read(write_temp("whole.mcap", bad)); },
                       {fmt::format("byte offset {}", second), "record of"});
  }
  // ROS 1, indexed: the second chunk's data length raised past the index.
  test::BagOptions bo;
  bo.per_chunk = 50;
  std::string b = test::rosbag1_file(s, bo);
  const std::size_t chunk2 = b.find("compression=none", b.find("compression=none") + 1);
  const std::size_t hstart = b.rfind(std::string("\x04\x00\x00\x00op=\x05", 8), chunk2) - 4;
  std::uint32_t hlen = 0, dlen = 0;
  std::memcpy(&hlen, b.data() + hstart, 4);
  std::memcpy(&dlen, b.data() + hstart + 4 + hlen, 4);
  dlen += 10000000;
  std::memcpy(b.data() + hstart + 4 + hlen, &dlen, 4);
  test::expect_error([&] { read(write_temp("index.bag", b)); }, {"runs past the bag's index", "corrupt record length"});
  // ROS 1, not indexed: a record inside the first chunk claims more than the chunk holds.
  bo.index = false;
  std::string u = test::rosbag1_file(s, bo);
  const std::size_t msg = u.find(std::string("op=\x02", 4));
  const std::size_t rec = msg - 4 - 4;  // its header length field
  std::memcpy(&hlen, u.data() + rec, 4);
  std::memcpy(&dlen, u.data() + rec + 4 + hlen, 4);
  dlen += 1000000;
  std::memcpy(u.data() + rec + 4 + hlen, &dlen, 4);
  test::expect_error([&] { read(write_temp("middle.bag", u)); }, {"runs past the end of the chunk"});
}

// D38: only the fields a ROS 1 reader reads are kept (a connection record of 20 million fields took
// 2.5 GB): one with 100,000 other fields is read, its topic, type and MD5 sum found among them.
TEST(HostileLogs, Ros1HeadersKeepOnlyTheFieldsTheyAreReadBy) {
  const auto s = test::imu_samples(40);
  using test::bag_field;
  using test::bag_record;
  using test::bin;
  std::string noise;
  for (int i = 0; i < 100000; ++i) noise += bag_field(fmt::format("f{}", i), "v");
  std::string inner = bag_record(
      bag_field("op", "\x07") + noise + bag_field("conn", bin<std::uint32_t>(0)) + bag_field("topic", "/imu"),
      noise + bag_field("type", "sensor_msgs/Imu") + bag_field("md5sum", "6a62c6daae103f4ff57a132d6f95cec2"));
  for (std::size_t i = 0; i < s.size(); ++i) {
    const std::uint64_t t_ns = s[i].t_us * 1000;
    inner += bag_record(bag_field("op", "\x02") + bag_field("conn", bin<std::uint32_t>(0)) +
                            bag_field("time", bin<std::uint64_t>((t_ns / 1000000000) | ((t_ns % 1000000000) << 32))),
                        test::ros1_imu(s[i], static_cast<std::uint32_t>(i)));
  }
  const std::string bag =
      "#ROSBAG V2.0\n" +
      bag_record(bag_field("op", "\x03") + bag_field("index_pos", bin<std::uint64_t>(0)) +
                     bag_field("conn_count", bin<std::uint32_t>(1)) + bag_field("chunk_count", bin<std::uint32_t>(1)),
                 "") +
      bag_record(bag_field("op", "\x05") + bag_field("compression", "none") +
                     bag_field("size", bin<std::uint32_t>(static_cast<std::uint32_t>(inner.size()))),
                 inner);
  const RateLog log = read(write_temp("fields.bag", bag));
  ASSERT_EQ(log.rows(), 40u);
  EXPECT_DOUBLE_EQ(log.t_s()[3], static_cast<double>(s[3].t_us) / 1e6);
}

// D29: a log from a pipe or FIFO reads as from its file: told by its first bytes, which are kept.
TEST(HostileLogs, PipesAndFifosReadAsTheirFiles) {
  const auto s = test::imu_samples(500);
  const fs::path dir = test::temp_dir("hostile-fifo");
  const std::string ulog = test::ulog_file(s);
  const std::string csv = "t,gx,gy,gz\n0.001,1,2,3\n0.002,1,2,3\n0.003,1.5,2,3\n";
  for (const std::string* bytes : {&ulog, &csv}) {
    const std::string file = (dir / "log").string(), fifo = (dir / "fifo").string();
    test::write_file(file, *bytes);
    fs::remove(fifo);
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    std::thread writer([&] { test::write_file(fifo, *bytes); });
    const RateLog from_fifo = read(fifo);
    writer.join();
    EXPECT_EQ(from_fifo.columns, read(file).columns);
    // A second reader opened while the first is open (a second pass) reads the same rows again.
    std::thread again([&] { test::write_file(fifo, *bytes); });
    LogReader first(fifo);
    RateLog a, b;
    ASSERT_TRUE(first.next(a));
    LogReader second(fifo);
    ASSERT_TRUE(second.next(b));
    again.join();
    EXPECT_EQ(a.columns, from_fifo.columns);
    EXPECT_EQ(b.columns, from_fifo.columns);
    EXPECT_EQ(first.format(), bytes == &ulog ? LogFormat::ulog : LogFormat::csv);
  }
}

// D41: an input that never ends is refused once it is longer than any log's line or text file.
TEST(HostileLogs, InputsThatNeverEndAreRefusedInBoundedMemory) {
  test::expect_error([&] { read("/dev/zero"); }, {"/dev/zero:1: more than 16 MiB without a line break"});
  test::expect_error([&] { read_text_file("/dev/zero"); }, {"/dev/zero", "more than 64 MiB"});
  test::expect_error([&] { LogReader reader("/dev/zero"); }, {"more than 16 MiB without a line break"});
}

}  // namespace
}  // namespace gyrocal
