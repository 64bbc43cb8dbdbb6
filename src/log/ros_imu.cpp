// What the three bag formats share: sensor_msgs/Imu in ROS 1 serialisation and in CDR, the clock of
// a bag's messages, and the choice of its Imu topic.
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {

// The 37 float64 after the header: orientation (4), its covariance (9), angular_velocity (3), its
// covariance (9), linear_acceleration (3), its covariance (9).
constexpr std::size_t kImuDoubles = 37;

template <typename Load>
void fill_imu(const std::uint8_t* d, ImuMessage& m, Load load) {
  for (int i = 0; i < 3; ++i) m.gyro_rad_s[i] = load(d + 8 * (13 + i));
  m.gyro_provided = load(d + 8 * 16) != -1.0;
  for (int i = 0; i < 3; ++i) m.accel_m_s2[i] = load(d + 8 * (25 + i));
}

}  // namespace

bool decode_ros1_imu(const std::uint8_t* p, std::size_t n, ImuMessage& m, std::string& error) {
  // Header: uint32 seq, time stamp (uint32 sec, uint32 nsec), string frame_id (uint32 length).
  if (n < 16) {
    error = fmt::format("{} bytes, fewer than a sensor_msgs/Imu header", n);
    return false;
  }
  const std::uint32_t sec = load_le<std::uint32_t>(p + 4), nsec = load_le<std::uint32_t>(p + 8);
  const std::uint32_t len = load_le<std::uint32_t>(p + 12);
  const std::size_t expected = 16 + static_cast<std::size_t>(len) + 8 * kImuDoubles;
  if (len > n || n != expected) {
    error = fmt::format("{} bytes, expected {} for a sensor_msgs/Imu with a frame_id of {} bytes", n,
                        len > n ? std::string("more") : std::to_string(expected), len);
    return false;
  }
  m.stamp_ns = static_cast<std::int64_t>(sec) * 1000000000 + nsec;
  fill_imu(p + 16 + len, m, [](const std::uint8_t* q) { return load_le<double>(q); });
  return true;
}

bool decode_cdr_imu(const std::uint8_t* p, std::size_t n, ImuMessage& m, std::string& error) {
  if (n < 4 + 12) {
    error = fmt::format("{} bytes, fewer than a CDR sensor_msgs/msg/Imu header", n);
    return false;
  }
  // Encapsulation (DDS-XTypes 1.3, 7.6.3.1.2): 0x0000/0x0001 CDR (XCDR1) big/little endian,
  // 0x0006/0x0007 PLAIN_CDR2, where 8-byte values align to 4.
  const unsigned kind = (unsigned(p[0]) << 8) | p[1];
  if (kind != 0 && kind != 1 && kind != 6 && kind != 7) {
    error = fmt::format("encapsulation 0x{:04x}: expected CDR (0x0000, 0x0001) or plain CDR2 (0x0006, 0x0007)", kind);
    return false;
  }
  const bool little = kind & 1u;
  const std::size_t align8 = kind >= 6 ? 4 : 8;
  const std::uint8_t* d = p + 4;  // alignment counts from here
  const std::size_t body = n - 4;
  auto u32 = [&](std::size_t at) { return little ? load_le<std::uint32_t>(d + at) : load_be<std::uint32_t>(d + at); };
  const std::int32_t sec = static_cast<std::int32_t>(u32(0));
  const std::uint32_t nsec = u32(4);
  const std::uint32_t len = u32(8);  // with the NUL
  std::size_t at = 12 + static_cast<std::size_t>(len);
  if (len > body) {
    error = fmt::format("frame_id of {} bytes in a message of {}", len, n);
    return false;
  }
  at = (at + align8 - 1) / align8 * align8;
  if (body != at + 8 * kImuDoubles) {
    error = fmt::format("{} bytes, expected {} for a sensor_msgs/msg/Imu with a frame_id of {} bytes", n,
                        4 + at + 8 * kImuDoubles, len);
    return false;
  }
  m.stamp_ns = static_cast<std::int64_t>(sec) * 1000000000 + nsec;
  if (little)
    fill_imu(d + at, m, [](const std::uint8_t* q) { return load_le<double>(q); });
  else
    fill_imu(d + at, m, [](const std::uint8_t* q) { return load_be<double>(q); });
  return true;
}

void ImuClock::add(SampleSink& sink,
                   const ImuMessage& m,
                   std::int64_t receive_ns,
                   const LogReadOptions& options,
                   const std::function<std::string()>& where) {
  if (!told_) {
    told_ = true;
    use_receive_ = m.stamp_ns == 0;
    notify(options, use_receive_
                        ? fmt::format("{}: warning: the messages' header.stamp is 0: time from {}, when the message "
                                      "was received, not when it was measured",
                                      path_, receive_)
                        : fmt::format("{}: time from header.stamp, the driver's time of the sample; gx,gy,gz from "
                                      "angular_velocity, converted from rad/s to deg/s; ax,ay,az from "
                                      "linear_acceleration in m/s^2",
                                      path_));
  }
  if (!m.gyro_provided)
    throw Error(
        fmt::format("{}: {}: the message says it has no angular velocity (covariance[0] = -1)", path_, where()));
  if (use_receive_ && receive_ns < 0)
    throw Error(fmt::format("{}: {}: a message record without its time", path_, where()));
  sink.add(seconds_of_ns(use_receive_ ? receive_ns : m.stamp_ns), m.gyro_rad_s, m.accel_m_s2, 0, where);
}

std::size_t choose_imu_topic(const std::vector<TopicChoice>& topics,
                             const std::string& wanted,
                             const std::string& imu_type,
                             const std::string& path,
                             const LogReadOptions& options) {
  // Names come from the file: escaped before they reach a message.
  const auto shown = [](const std::string& name) { return clipped(name, 200); };
  std::vector<std::size_t> imu;
  for (std::size_t i = 0; i < topics.size(); ++i)
    if (topics[i].type == imu_type) imu.push_back(i);
  auto listing = [&] {
    std::string s;
    for (std::size_t i : imu)
      s += fmt::format("{}{}{}", s.empty() ? "" : ", ", shown(topics[i].name),
                       topics[i].messages ? fmt::format(" ({} messages)", topics[i].messages) : std::string());
    return s.empty() ? std::string("none") : s;
  };
  std::size_t chosen = topics.size();
  if (!wanted.empty()) {
    for (std::size_t i = 0; i < topics.size(); ++i)
      if (topics[i].name == wanted) chosen = i;
    if (chosen == topics.size())
      throw Error(fmt::format("{}: --topic {}: no such topic; the {} topics are: {}", path, clipped(wanted), imu_type,
                              listing()));
    if (topics[chosen].type != imu_type)
      throw Error(fmt::format("{}: --topic {}: the topic is {}, expected {}; the {} topics are: {}", path,
                              shown(wanted), clipped(topics[chosen].type), imu_type, imu_type, listing()));
  } else {
    if (imu.empty()) {
      std::string all;
      for (const auto& t : topics) all += fmt::format("{}{} ({})", all.empty() ? "" : ", ", t.name, t.type);
      throw Error(fmt::format("{}: no {} topic in the file; its topics are: {}", path, imu_type,
                              all.empty() ? std::string("none") : clipped(all, 400)));  // escaped by clipped
    }
    chosen = imu.front();
    for (std::size_t i : imu)
      if (topics[i].name.find("raw") != std::string::npos) {
        chosen = i;
        break;
      }
  }
  std::string others;
  for (std::size_t i : imu)
    if (i != chosen) others += fmt::format("{}{}", others.empty() ? "" : ", ", shown(topics[i].name));
  const bool raw = topics[chosen].name.find("raw") != std::string::npos;
  notify(options, fmt::format("{}: reading {} ({}){}{}", path, shown(topics[chosen].name), imu_type,
                              !wanted.empty() ? ""
                              : raw           ? ", the Imu topic whose name says raw"
                                              : ", the first Imu topic",
                              others.empty() ? "" : "; other Imu topics: " + others + " (choose with --topic)"));
  return chosen;
}

}  // namespace gyrocal::internal
