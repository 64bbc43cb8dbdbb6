// Small writers of each binary log format, from the same specifications as the readers, for the
// cases the real files do not cover: every compression, IMU messages in MCAP, big-endian CDR,
// multi-instance topics, cut-off files, a missing index or summary. Shared by the tests, the
// benchmarks and the fuzz targets' seeds.
#pragma once

#include <bzlib.h>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <lz4frame.h>
#include <sqlite3.h>
#include <stdexcept>
#include <string>
#include <vector>
#include <zstd.h>

namespace gyrocal::test {

struct ImuSample {
  std::uint64_t t_us = 0;
  double gyro_rad_s[3] = {0, 0, 0};
  double accel_m_s2[3] = {0, 0, 9.8};
  double temp_c = 25;
};

// n samples at rate_hz from t0_us, with distinct, exactly representable float values.
inline std::vector<ImuSample> imu_samples(std::size_t n, double rate_hz = 200, std::uint64_t t0_us = 1000000) {
  std::vector<ImuSample> s(n);
  for (std::size_t i = 0; i < n; ++i) {
    s[i].t_us = t0_us + static_cast<std::uint64_t>(std::llround(static_cast<double>(i) * 1e6 / rate_hz));
    for (int k = 0; k < 3; ++k) {
      s[i].gyro_rad_s[k] = static_cast<float>(0.001 * static_cast<double>((i * 7 + k * 13) % 101) - 0.05 + k);
      s[i].accel_m_s2[k] = static_cast<float>(k == 2 ? 9.80 + 0.001 * static_cast<double>(i % 17) : 0.01 * k);
    }
    s[i].temp_c = static_cast<float>(25.0 + 0.01 * static_cast<double>(i % 50));
  }
  return s;
}

template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof v);
  out.append(b, sizeof v);
}
template <typename T>
void put_be(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof v);
  for (std::size_t i = sizeof(T); i-- > 0;) out.push_back(b[i]);
}

// PX4 ULog --------------------------------------------------------------------------------------

struct ULogOptions {
  int instances = 1;      // sensor_gyro multi_id 0..instances-1 (instance k's rates are + k)
  bool combined = true;   // also sensor_combined, 2 samples for each gyro sample
  bool appended = false;  // the flag bits say data appended, at the end of the file
  bool fifo = false;      // sensor_gyro_fifo instead of sensor_gyro: 4 samples per message
  bool accel = true;      // sensor_accel of every instance, each sample after its gyro sample
};

inline std::string ulog_message(char type, const std::string& payload) {
  std::string m;
  put<std::uint16_t>(m, static_cast<std::uint16_t>(payload.size()));
  m.push_back(type);
  return m + payload;
}

inline std::string ulog_file(const std::vector<ImuSample>& samples,
                             const ULogOptions& o = {},
                             std::vector<std::size_t>* message_ends = nullptr) {
  std::string f("ULog\x01\x12\x35\x01", 8);
  put<std::uint64_t>(f, 1000);
  std::string flags(40, '\0');
  if (o.appended) flags[8] = 1;
  const std::size_t flags_at = f.size() + 3;
  f += ulog_message('B', flags);
  f += ulog_message('F',
                    "sensor_gyro:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float "
                    "y;float z;float temperature;uint32_t error_count;uint8_t[3] clip_counter;uint8_t samples;"
                    "uint8_t[4] _padding0;");
  f += ulog_message('F',
                    "sensor_accel:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float "
                    "y;float z;float temperature;uint32_t error_count;uint8_t[3] clip_counter;uint8_t samples;"
                    "uint8_t[4] _padding0;");
  f += ulog_message('F',
                    "sensor_gyro_fifo:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float "
                    "dt;float scale;uint8_t samples;int16_t[32] x;int16_t[32] y;int16_t[32] z;uint8_t[1] "
                    "_padding0;");
  f += ulog_message('F',
                    "sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;int32_t "
                    "accelerometer_timestamp_relative;float[3] accelerometer_m_s2;uint32_t "
                    "accelerometer_integral_dt;uint8_t accelerometer_clipping;uint8_t[3] _padding0;");
  {
    std::string info;
    const std::string key = "char[6] sys_name";
    info.push_back(static_cast<char>(key.size()));
    f += ulog_message('I', info + key + "gyrosm");
  }
  std::uint16_t id = 0;
  for (int k = 0; k < o.instances; ++k) {
    std::string a;
    a.push_back(static_cast<char>(k));
    put<std::uint16_t>(a, id++);
    f += ulog_message('A', a + (o.fifo ? "sensor_gyro_fifo" : "sensor_gyro"));
  }
  const std::uint16_t accel_id = id;
  const bool accel = o.accel && !o.fifo;
  if (accel)
    for (int k = 0; k < o.instances; ++k) {
      std::string a;
      a.push_back(static_cast<char>(k));
      put<std::uint16_t>(a, id++);
      f += ulog_message('A', a + "sensor_accel");
    }
  const std::uint16_t combined_id = id;
  if (o.combined) {
    std::string a(1, '\0');
    put<std::uint16_t>(a, combined_id);
    f += ulog_message('A', a + "sensor_combined");
  }
  f += ulog_message('L', std::string("6") + std::string(8, '\0') + "a log string");
  auto end = [&] {
    if (message_ends) message_ends->push_back(f.size());
  };
  end();
  const std::size_t per = o.fifo ? 4 : 1;
  for (std::size_t i = 0; i + per <= samples.size(); i += per) {
    const ImuSample& s = samples[i + per - 1];
    for (int k = 0; k < o.instances; ++k) {
      std::string d;
      put<std::uint16_t>(d, static_cast<std::uint16_t>(k));
      put<std::uint64_t>(d, s.t_us + 150);
      put<std::uint64_t>(d, s.t_us);
      put<std::uint32_t>(d, 2424842u + static_cast<std::uint32_t>(k));
      if (o.fifo) {
        put<float>(d, 5000.0f);  // dt, us (200 Hz)
        put<float>(d, 0.001f);   // scale: rad/s per count
        d.push_back(static_cast<char>(per));
        for (int axis = 0; axis < 3; ++axis)
          for (std::size_t j = 0; j < 32; ++j)
            put<std::int16_t>(d, j < per
                                     ? static_cast<std::int16_t>(std::lround(samples[i + j].gyro_rad_s[axis] * 1000))
                                     : std::int16_t(0));
      } else {
        for (int axis = 0; axis < 3; ++axis) put<float>(d, static_cast<float>(s.gyro_rad_s[axis] + k));
        put<float>(d, static_cast<float>(s.temp_c));
        put<std::uint32_t>(d, 0);
        d.append(4, '\0');  // clip_counter, samples; the padding is not written
      }
      f += ulog_message('D', d);
      end();
      if (accel) {
        std::string a;
        put<std::uint16_t>(a, static_cast<std::uint16_t>(accel_id + k));
        put<std::uint64_t>(a, s.t_us + 160);
        put<std::uint64_t>(a, s.t_us + 20);
        put<std::uint32_t>(a, 2424843u);
        for (int axis = 0; axis < 3; ++axis) put<float>(a, static_cast<float>(s.accel_m_s2[axis]));
        put<float>(a, static_cast<float>(s.temp_c));
        put<std::uint32_t>(a, 0);
        a.append(4, '\0');
        f += ulog_message('D', a);
        end();
      }
    }
    if (o.combined)
      for (int half = 0; half < 2; ++half) {
        std::string d;
        put<std::uint16_t>(d, combined_id);
        put<std::uint64_t>(d, s.t_us + 2500u * static_cast<unsigned>(half) + 10);
        for (int axis = 0; axis < 3; ++axis) put<float>(d, 0.5f);
        put<std::uint32_t>(d, 2500);
        put<std::int32_t>(d, 0);
        for (int axis = 0; axis < 3; ++axis) put<float>(d, static_cast<float>(s.accel_m_s2[axis]));
        put<std::uint32_t>(d, 2500);
        d.push_back('\0');
        f += ulog_message('D', d);
        end();
      }
  }
  if (o.appended) {
    const std::uint64_t at = f.size();
    std::memcpy(f.data() + flags_at + 16, &at, 8);
    std::string l = std::string("6") + std::string(8, '\0') + "appended";
    f += ulog_message('L', l);
    end();
  }
  return f;
}

// ArduPilot DataFlash ---------------------------------------------------------------------------

inline std::string df_fmt(std::uint8_t type,
                          std::uint8_t length,
                          const std::string& name,
                          const std::string& format,
                          const std::string& columns) {
  std::string r("\xa3\x95\x80", 3);
  r.push_back(static_cast<char>(type));
  r.push_back(static_cast<char>(length));
  auto field = [&](const std::string& s, std::size_t n) {
    std::string v = s.substr(0, n);
    v.resize(n, '\0');
    r += v;
  };
  field(name, 4);
  field(format, 16);
  field(columns, 64);
  return r;
}

// New-style logs: one IMU message with an instance column I, and FMTU/UNIT records when `units`.
inline std::string dataflash_file(const std::vector<ImuSample>& samples,
                                  int instances = 2,
                                  bool units = true,
                                  std::vector<std::size_t>* record_ends = nullptr,
                                  const char* gyro_unit = "rad/s") {
  std::string f = df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  f += df_fmt(129, 3 + 8 + 1 + 64, "UNIT", "QbZ", "TimeUS,Id,Label");
  f += df_fmt(130, 3 + 8 + 1 + 16 + 16, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds");
  f += df_fmt(131, 3 + 8 + 1 + 6 * 4 + 4 + 4 + 4 + 1 + 1 + 2 + 2, "IMU", "QBffffffIIfBBHH",
              "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz");
  auto head = [](std::uint8_t type) { return std::string("\xa3\x95", 2) + static_cast<char>(type); };
  if (units) {
    for (auto [id, label] : {std::pair<char, const char*>{'s', "s"},
                             {'E', gyro_unit},
                             {'o', "m/s/s"},
                             {'O', "degC"},
                             {'-', ""},
                             {'#', "instance"}}) {
      std::string r = head(129);
      put<std::uint64_t>(r, 0);
      r.push_back(id);
      std::string l(label);
      l.resize(64, '\0');
      f += r + l;
    }
    std::string r = head(130);
    put<std::uint64_t>(r, 0);
    r.push_back(static_cast<char>(131));
    std::string u = "s#EEEooo--O----", m = "F--------------";
    u.resize(16, '\0');
    m.resize(16, '\0');
    f += r + u + m;
  }
  if (record_ends) record_ends->push_back(f.size());
  for (const ImuSample& s : samples)
    for (int k = 0; k < instances; ++k) {
      std::string r = head(131);
      put<std::uint64_t>(r, s.t_us);
      r.push_back(static_cast<char>(k));
      for (double g : s.gyro_rad_s) put<float>(r, static_cast<float>(g + k));
      for (double a : s.accel_m_s2) put<float>(r, static_cast<float>(a));
      put<std::uint32_t>(r, 0);
      put<std::uint32_t>(r, 0);
      put<float>(r, static_cast<float>(s.temp_c));
      r.push_back(1);
      r.push_back(1);
      put<std::uint16_t>(r, 8000);
      put<std::uint16_t>(r, 4000);
      f += r;
      if (record_ends) record_ends->push_back(f.size());
    }
  return f;
}

// sensor_msgs/Imu -------------------------------------------------------------------------------

inline void imu_doubles(std::string& out, const ImuSample& s, bool big_endian) {
  auto d = [&](double v) { big_endian ? put_be<double>(out, v) : put<double>(out, v); };
  for (int i = 0; i < 4; ++i) d(i == 3 ? 1.0 : 0.0);
  for (int i = 0; i < 9; ++i) d(0);
  for (double g : s.gyro_rad_s) d(g);
  for (int i = 0; i < 9; ++i) d(0);
  for (double a : s.accel_m_s2) d(a);
  for (int i = 0; i < 9; ++i) d(0);
}

inline std::string ros1_imu(const ImuSample& s, std::uint32_t seq, const std::string& frame = "imu_link") {
  std::string m;
  put<std::uint32_t>(m, seq);
  put<std::uint32_t>(m, static_cast<std::uint32_t>(s.t_us / 1000000));
  put<std::uint32_t>(m, static_cast<std::uint32_t>(s.t_us % 1000000) * 1000);
  put<std::uint32_t>(m, static_cast<std::uint32_t>(frame.size()));
  m += frame;
  imu_doubles(m, s, false);
  return m;
}

// CDR (XCDR1) sensor_msgs/msg/Imu, either endianness.
inline std::string cdr_imu(const ImuSample& s, bool big_endian = false, const std::string& frame = "imu_link") {
  std::string m;
  m += big_endian ? std::string("\0\0\0\0", 4) : std::string("\0\x01\0\0", 4);
  auto u32 = [&](std::uint32_t v) { big_endian ? put_be<std::uint32_t>(m, v) : put<std::uint32_t>(m, v); };
  u32(static_cast<std::uint32_t>(s.t_us / 1000000));
  u32(static_cast<std::uint32_t>(s.t_us % 1000000) * 1000);
  u32(static_cast<std::uint32_t>(frame.size() + 1));
  m += frame;
  m.push_back('\0');
  while ((m.size() - 4) % 8) m.push_back('\0');
  imu_doubles(m, s, big_endian);
  return m;
}

// ROS 1 bag -------------------------------------------------------------------------------------

inline std::string bag_field(const std::string& name, const std::string& value) {
  std::string f;
  put<std::uint32_t>(f, static_cast<std::uint32_t>(name.size() + 1 + value.size()));
  return f + name + "=" + value;
}
template <typename T>
std::string bin(T v) {
  std::string s;
  put<T>(s, v);
  return s;
}
inline std::string bag_record(const std::string& header, const std::string& data) {
  std::string r;
  put<std::uint32_t>(r, static_cast<std::uint32_t>(header.size()));
  r += header;
  put<std::uint32_t>(r, static_cast<std::uint32_t>(data.size()));
  return r + data;
}

inline std::string bz2_compress(const std::string& in) {
  std::string out(in.size() + in.size() / 100 + 600 + 1, '\0');
  unsigned int n = static_cast<unsigned int>(out.size());
  if (BZ2_bzBuffToBuffCompress(out.data(), &n, const_cast<char*>(in.data()), static_cast<unsigned int>(in.size()), 9, 0,
                               0) != BZ_OK)
    throw std::runtime_error("bz2");
  out.resize(n);
  return out;
}
inline std::string lz4_compress(const std::string& in) {
  std::string out(LZ4F_compressFrameBound(in.size(), nullptr), '\0');
  const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr);
  if (LZ4F_isError(n)) throw std::runtime_error("lz4");
  out.resize(n);
  return out;
}
inline std::string zstd_compress(const std::string& in) {
  std::string out(ZSTD_compressBound(in.size()), '\0');
  const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), 3);
  if (ZSTD_isError(n)) throw std::runtime_error("zstd");
  out.resize(n);
  return out;
}

struct BagOptions {
  std::string compression = "none";  // none, bz2, lz4
  bool index = true;                 // index section and index_pos (false: a recording that did not close)
  std::size_t per_chunk = 64;        // messages per chunk
  std::string topic = "/imu/data_raw";
};

inline std::string rosbag1_file(const std::vector<ImuSample>& samples, const BagOptions& o = {}) {
  const std::string imu_md5 = "6a62c6daae103f4ff57a132d6f95cec2";
  auto connection = [&](std::uint32_t id, const std::string& topic, const std::string& type, const std::string& md5) {
    std::string data = bag_field("topic", topic) + bag_field("type", type) + bag_field("md5sum", md5) +
                       bag_field("message_definition", "# the definition");
    return bag_record(bag_field("op", "\x07") + bag_field("conn", bin<std::uint32_t>(id)) + bag_field("topic", topic),
                      data);
  };
  std::string f = "#ROSBAG V2.0\n";
  const std::size_t header_at = f.size();
  f += bag_record(bag_field("op", "\x03") + bag_field("index_pos", bin<std::uint64_t>(0)) +
                      bag_field("conn_count", bin<std::uint32_t>(2)) + bag_field("chunk_count", bin<std::uint32_t>(0)),
                  std::string(4096 - 4 - 4 - 69, ' '));
  std::vector<std::pair<std::uint64_t, std::size_t>> chunks;
  for (std::size_t first = 0; first < samples.size(); first += o.per_chunk) {
    std::string inner;
    if (first == 0) {
      inner += connection(0, o.topic, "sensor_msgs/Imu", imu_md5);
      inner += connection(1, "/scan", "sensor_msgs/LaserScan", "90c7ef2dc6895d81024acba2ac42f369");
    }
    const std::size_t last = std::min(samples.size(), first + o.per_chunk);
    for (std::size_t i = first; i < last; ++i) {
      const std::uint64_t t_ns = (samples[i].t_us + 300) * 1000;
      const std::uint64_t time = (t_ns / 1000000000) | ((t_ns % 1000000000) << 32);
      inner += bag_record(bag_field("op", "\x02") + bag_field("conn", bin<std::uint32_t>(0)) +
                              bag_field("time", bin<std::uint64_t>(time)),
                          ros1_imu(samples[i], static_cast<std::uint32_t>(i)));
      if (i % 10 == 0)
        inner += bag_record(bag_field("op", "\x02") + bag_field("conn", bin<std::uint32_t>(1)) +
                                bag_field("time", bin<std::uint64_t>(time)),
                            std::string(40, 'x'));
    }
    const std::string data = o.compression == "bz2"   ? bz2_compress(inner)
                             : o.compression == "lz4" ? lz4_compress(inner)
                                                      : inner;
    chunks.emplace_back(f.size(), last - first);
    f += bag_record(bag_field("op", "\x05") + bag_field("compression", o.compression) +
                        bag_field("size", bin<std::uint32_t>(static_cast<std::uint32_t>(inner.size()))),
                    data);
  }
  if (o.index) {
    const std::uint64_t index_pos = f.size();
    f += connection(0, o.topic, "sensor_msgs/Imu", imu_md5);
    f += connection(1, "/scan", "sensor_msgs/LaserScan", "90c7ef2dc6895d81024acba2ac42f369");
    for (const auto& [pos, count] : chunks) {
      std::string data = bin<std::uint32_t>(0) + bin<std::uint32_t>(static_cast<std::uint32_t>(count));
      f += bag_record(bag_field("op", "\x06") + bag_field("ver", bin<std::uint32_t>(1)) +
                          bag_field("chunk_pos", bin<std::uint64_t>(pos)) +
                          bag_field("start_time", bin<std::uint64_t>(0)) +
                          bag_field("end_time", bin<std::uint64_t>(0)) + bag_field("count", bin<std::uint32_t>(1)),
                      data);
    }
    // index_pos is the first header field's value: its place in the bag header record.
    const std::size_t at = f.find("index_pos=", header_at) + 10;
    std::memcpy(f.data() + at, &index_pos, 8);
  }
  return f;
}

// MCAP ------------------------------------------------------------------------------------------

inline std::string mcap_string(const std::string& s) {
  return bin<std::uint32_t>(static_cast<std::uint32_t>(s.size())) + s;
}
inline std::string mcap_record(std::uint8_t op, const std::string& content) {
  std::string r(1, static_cast<char>(op));
  put<std::uint64_t>(r, content.size());
  return r + content;
}
inline std::uint32_t test_crc32(const std::string& s) {
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
  }
  return ~c;
}

struct McapOptions {
  std::string compression;  // "", lz4, zstd
  bool summary = true;      // DataEnd, summary and footer (false: a recording that did not close)
  bool big_endian = false;  // the messages' CDR
  std::size_t per_chunk = 64;
  std::string topic = "/imu";
};

inline std::string mcap_file(const std::vector<ImuSample>& samples, const McapOptions& o = {}) {
  std::string f("\x89MCAP0\r\n", 8);
  f += mcap_record(0x01, mcap_string("ros2") + mcap_string("gyrocal test writer"));
  const std::string schema = mcap_record(0x03, bin<std::uint16_t>(1) + mcap_string("sensor_msgs/msg/Imu") +
                                                   mcap_string("ros2msg") + mcap_string("std_msgs/Header header\n..."));
  const std::string schema2 = mcap_record(0x03, bin<std::uint16_t>(2) + mcap_string("std_msgs/msg/String") +
                                                    mcap_string("ros2msg") + mcap_string("string data"));
  const std::string channel = mcap_record(0x04, bin<std::uint16_t>(1) + bin<std::uint16_t>(1) + mcap_string(o.topic) +
                                                    mcap_string("cdr") + bin<std::uint32_t>(0));
  const std::string channel2 =
      mcap_record(0x04, bin<std::uint16_t>(2) + bin<std::uint16_t>(2) + mcap_string("/chatter") + mcap_string("cdr") +
                            bin<std::uint32_t>(0));
  for (std::size_t first = 0; first < samples.size(); first += o.per_chunk) {
    std::string inner = first == 0 ? schema + schema2 + channel + channel2 : std::string();
    const std::size_t last = std::min(samples.size(), first + o.per_chunk);
    for (std::size_t i = first; i < last; ++i) {
      const std::uint64_t t_ns = (samples[i].t_us + 300) * 1000;
      inner += mcap_record(0x05, bin<std::uint16_t>(1) + bin<std::uint32_t>(static_cast<std::uint32_t>(i)) +
                                     bin<std::uint64_t>(t_ns) + bin<std::uint64_t>(t_ns) +
                                     cdr_imu(samples[i], o.big_endian));
      if (i % 10 == 0)
        inner += mcap_record(0x05, bin<std::uint16_t>(2) + bin<std::uint32_t>(0) + bin<std::uint64_t>(t_ns) +
                                       bin<std::uint64_t>(t_ns) + std::string("\0\x01\0\0\x03\0\0\0hi\0", 11));
    }
    const std::string data = o.compression == "lz4"    ? lz4_compress(inner)
                             : o.compression == "zstd" ? zstd_compress(inner)
                                                       : inner;
    f += mcap_record(0x06, bin<std::uint64_t>(0) + bin<std::uint64_t>(0) + bin<std::uint64_t>(inner.size()) +
                               bin<std::uint32_t>(test_crc32(inner)) + mcap_string(o.compression) +
                               bin<std::uint64_t>(data.size()) + data);
  }
  if (!o.summary) return f;
  f += mcap_record(0x0F, bin<std::uint32_t>(0));
  const std::uint64_t summary = f.size();
  f += schema + schema2 + channel + channel2;
  f += mcap_record(0x02, bin<std::uint64_t>(summary) + bin<std::uint64_t>(0) + bin<std::uint32_t>(0));
  f += std::string("\x89MCAP0\r\n", 8);
  return f;
}

// rosbag2 sqlite3 -------------------------------------------------------------------------------

// Writes a Foxy-style bag database (topics and messages only) at path.
inline void write_rosbag2_db(const std::string& path,
                             const std::vector<ImuSample>& samples,
                             bool big_endian = false,
                             const std::string& topic = "/imu") {
  sqlite3* db = nullptr;
  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK) throw std::runtime_error("sqlite open");
  auto exec = [&](const char* sql) {
    if (sqlite3_exec(db, sql, nullptr, nullptr, nullptr) != SQLITE_OK) throw std::runtime_error(sqlite3_errmsg(db));
  };
  exec(
      "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format "
      "TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
      "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data "
      "BLOB NOT NULL);"
      "CREATE INDEX timestamp_idx ON messages (timestamp ASC);");
  sqlite3_stmt* t = nullptr;
  sqlite3_prepare_v2(db, "INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", -1, &t, nullptr);
  auto topic_row = [&](int id, const std::string& name, const char* type) {
    sqlite3_bind_int(t, 1, id);
    sqlite3_bind_text(t, 2, name.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(t, 3, type, -1, SQLITE_STATIC);
    sqlite3_step(t);
    sqlite3_reset(t);
  };
  topic_row(1, "/battery", "sensor_msgs/msg/BatteryState");
  topic_row(2, topic, "sensor_msgs/msg/Imu");
  sqlite3_finalize(t);
  exec("BEGIN");
  sqlite3_stmt* m = nullptr;
  sqlite3_prepare_v2(db, "INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", -1, &m, nullptr);
  for (const ImuSample& s : samples) {
    const std::string blob = cdr_imu(s, big_endian);
    sqlite3_bind_int(m, 1, 2);
    sqlite3_bind_int64(m, 2, static_cast<sqlite3_int64>((s.t_us + 300) * 1000));
    sqlite3_bind_blob(m, 3, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
    sqlite3_step(m);
    sqlite3_reset(m);
    sqlite3_bind_int(m, 1, 1);
    sqlite3_bind_blob(m, 3, "xx", 2, SQLITE_STATIC);
    sqlite3_step(m);
    sqlite3_reset(m);
  }
  sqlite3_finalize(m);
  exec("COMMIT");
  sqlite3_close(db);
}

}  // namespace gyrocal::test
