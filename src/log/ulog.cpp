// PX4 ULog, from the "ULog File Format" specification in the PX4 User Guide (docs.px4.io,
// dev_log/ulog_file_format): a 16-byte header, then messages of uint16 size, uint8 type and a
// payload; the 'F' messages define the layout of every logged topic, 'A' subscribes a topic
// instance to a msg_id, 'D' carries its data. Little-endian, packed, trailing padding not written.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <map>
#include <optional>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {

enum class Kind { i8, u8, i16, u16, i32, u32, i64, u64, f32, f64, boolean, character, nested };

double load_value(const std::uint8_t* p, Kind k);

struct Field {
  std::string name;
  Kind kind = Kind::u8;
  std::size_t offset = 0, size = 0, count = 1;  // size of one element
  // Element i of the field in a message's data, at the field's own element size and type.
  double value(const std::uint8_t* d, std::size_t i = 0) const { return load_value(d + offset + i * size, kind); }
};

const char* kind_name(Kind k) {
  static constexpr const char* names[] = {"int8_t",   "uint8_t", "int16_t",      "uint16_t", "int32_t",
                                          "uint32_t", "int64_t", "uint64_t",     "float",    "double",
                                          "bool",     "char",    "a nested type"};
  return names[static_cast<int>(k)];
}

// The kinds a bound field may have.
constexpr std::initializer_list<Kind> kReal = {Kind::f32, Kind::f64};
constexpr std::initializer_list<Kind> kNumber = {Kind::i8,  Kind::u8,  Kind::i16, Kind::u16, Kind::i32,
                                                 Kind::u32, Kind::i64, Kind::u64, Kind::f32, Kind::f64};
constexpr std::initializer_list<Kind> kInt16 = {Kind::i16};
constexpr std::initializer_list<Kind> kFloat = {Kind::f32};

struct Format {
  std::vector<Field> fields;
  std::size_t size = 0;      // with padding
  std::size_t unpadded = 0;  // without the trailing _padding fields, which 'D' messages leave out
  const Field* find(std::string_view name) const {
    for (const Field& f : fields)
      if (f.name == name) return &f;
    return nullptr;
  }
};

std::optional<std::pair<Kind, std::size_t>> basic_type(std::string_view t) {
  static const std::pair<std::string_view, std::pair<Kind, std::size_t>> types[] = {
      {"int8_t", {Kind::i8, 1}},    {"uint8_t", {Kind::u8, 1}},   {"int16_t", {Kind::i16, 2}},
      {"uint16_t", {Kind::u16, 2}}, {"int32_t", {Kind::i32, 4}},  {"uint32_t", {Kind::u32, 4}},
      {"int64_t", {Kind::i64, 8}},  {"uint64_t", {Kind::u64, 8}}, {"float", {Kind::f32, 4}},
      {"double", {Kind::f64, 8}},   {"bool", {Kind::boolean, 1}}, {"char", {Kind::character, 1}}};
  for (const auto& [name, type] : types)
    if (name == t) return type;
  return std::nullopt;
}

double load_value(const std::uint8_t* p, Kind k) {
  switch (k) {
    case Kind::i8:
      return static_cast<std::int8_t>(p[0]);
    case Kind::u8:
    case Kind::boolean:
    case Kind::character:
      return p[0];
    case Kind::i16:
      return load_le<std::int16_t>(p);
    case Kind::u16:
      return load_le<std::uint16_t>(p);
    case Kind::i32:
      return load_le<std::int32_t>(p);
    case Kind::u32:
      return load_le<std::uint32_t>(p);
    case Kind::i64:
      return static_cast<double>(load_le<std::int64_t>(p));
    case Kind::u64:
      return static_cast<double>(load_le<std::uint64_t>(p));
    case Kind::f32:
      return load_le<float>(p);
    case Kind::f64:
      return load_le<double>(p);
    case Kind::nested:
      break;
  }
  return NAN;
}

// Timestamps are us since boot: whole numbers below 2^53 us (285 years), which a double holds
// exactly, so that the sink's time order compares the logged values themselves.
constexpr double kMaxTimeUs = 9007199254740992.0;

// The topics a gyro can be read from: how each is laid out (its fields are bound by layout, once,
// when the topic is chosen; a message is decoded by it), whether it is the sensor's own output,
// and what it is.
enum class GyroLayout {
  sample,      // sensor_gyro: x, y, z and temperature; sensor_accel beside it
  fifo,        // sensor_gyro_fifo: int16 x[32], y[32], z[32] with scale, dt and samples
  vector,      // sensor_combined, vehicle_angular_velocity: a float[3] of rad/s
  delta_angle  // vehicle_imu: delta_angle over delta_angle_dt
};
struct TopicInfo {
  std::string_view name;
  GyroLayout layout;
  bool raw;
  std::string_view what;
};
constexpr TopicInfo kTopics[] = {
    {"sensor_gyro", GyroLayout::sample, true, "the sensor's output in the FRD board frame, before PX4's calibration"},
    {"sensor_gyro_fifo", GyroLayout::fifo, true, "the sensor's FIFO at its full rate, before PX4's calibration"},
    {"sensor_combined", GyroLayout::vector, false, "calibrated and averaged by PX4"},
    {"vehicle_imu", GyroLayout::delta_angle, false, "calibrated and integrated by PX4 (delta angles)"},
    {"vehicle_angular_velocity", GyroLayout::vector, false, "calibrated, bias-corrected and filtered by PX4"},
};

const TopicInfo* topic_info(std::string_view name) {
  for (const TopicInfo& t : kTopics)
    if (t.name == name) return &t;
  return nullptr;
}

class ULogStream final : public FileReader {
 public:
  ULogStream(const std::string& path, const LogReadOptions& read_options)
      : FileReader(path, read_options, {}, {"log", "message", "the log"}) {
    const std::uint8_t* h = file().need(16);
    if (!h) throw_at_offset(path, 0, "a ULog file of fewer than 16 bytes: expected its header");
    if (h[7] != 1) notify(options(), fmt::format("{}: ULog version {}, read as version 1", path, h[7]));
    file().skip(16);
    read_definitions();
    // The subscriptions at the start of the data section tell which raw topics are logged.
    const std::uint64_t data_start = file().offset();
    quiet_ = true;
    std::uint16_t size = 0;
    while (file().offset() - data_start < (std::uint64_t(4) << 20)) {
      const std::uint8_t* p = message(size);
      if (!p) break;
      if (message_type_ == 'A' && size > 3) {
        subscribed_.emplace(reinterpret_cast<const char*>(p + 3), size - 3u);
        subscribed_instances_.emplace(std::string(reinterpret_cast<const char*>(p + 3), size - 3u), p[0]);
      }
    }
    quiet_ = false;
    file().seek(data_start);
    choose();
  }

 private:
  std::map<std::string, std::string, std::less<>> format_text_;  // name -> "type field;..."
  std::map<std::string, Format, std::less<>> formats_;
  std::map<std::string, std::uint64_t, std::less<>> format_offset_;  // name -> its 'F' message
  std::array<std::uint64_t, 3> appended_{0, 0, 0};
  std::string topic_;
  const TopicInfo* info_ = nullptr;
  int instance_ = 0;
  const Format* format_ = nullptr;
  std::map<std::uint16_t, std::pair<std::string, int>> subscriptions_;  // msg_id -> topic, multi_id
  std::map<std::pair<std::string, int>, std::size_t> messages_;         // per topic instance
  std::set<std::uint16_t> selected_;
  // Where in a message the values are.
  const Field *t_ = nullptr, *gyro_[3] = {nullptr, nullptr, nullptr}, *accel_ = nullptr, *temp_ = nullptr;
  const Field *dt_ = nullptr, *dv_dt_ = nullptr, *scale_ = nullptr, *samples_ = nullptr;
  std::string clock_;
  std::size_t dropouts_ = 0;
  double dropout_ms_ = 0;
  std::uint64_t message_offset_ = 0;
  char message_type_ = 0;
  bool quiet_ = false;
  std::set<std::string, std::less<>> subscribed_;  // topics subscribed near the start of the data
  std::set<std::pair<std::string, int>> subscribed_instances_;
  // sensor_gyro's accelerometer: sensor_accel of the same instance, its latest sample held at each
  // gyro sample; the gyro samples before the first accelerometer sample wait for it.
  struct PendingGyro {
    double t_us, g[3], temp;
    std::uint64_t offset;
  };
  const Format* accel_format_ = nullptr;
  const Field* accel_xyz_[3] = {nullptr, nullptr, nullptr};
  std::set<std::uint16_t> accel_ids_;
  bool have_accel_ = false;
  double last_accel_[3] = {0, 0, 0};
  std::vector<PendingGyro> pending_;

  std::string where() const { return fmt::format("byte offset {} ('{}' message)", message_offset_, message_type_); }
  [[noreturn]] void fail(const std::string& what) const { FileReader::fail(message_offset_, what); }

  // The next message's header and payload; false at the end of the file (a cut-off last message
  // is warned of). Within appended data, a message that would run past the next appended offset
  // is cut off there, as the specification's appended-data flag means.
  const std::uint8_t* message(std::uint16_t& size) {
    while (true) {
      message_offset_ = file().offset();
      for (std::uint64_t a : appended_)
        if (a > message_offset_ && a < message_offset_ + 3) {
          file().seek(a);
          message_offset_ = a;
        }
      const std::uint8_t* h = file().need(3);
      if (!h) {
        if (file().available() > 0) truncated("a message header");
        return nullptr;
      }
      size = load_le<std::uint16_t>(h);
      message_type_ = static_cast<char>(h[2]);
      std::uint64_t next_appended = 0;
      for (std::uint64_t a : appended_)
        if (a > message_offset_ + 3 && a < message_offset_ + 3 + size && (next_appended == 0 || a < next_appended))
          next_appended = a;
      if (next_appended) {  // the log was cut here and data appended: go on from the appended part
        file().seek(next_appended);
        continue;
      }
      const std::uint8_t* p = file().need(3 + std::size_t(size));
      if (!p) {
        truncated(fmt::format("a '{}' message of {} bytes", printable(message_type_), size));
        return nullptr;
      }
      file().skip(3 + std::size_t(size));
      return p + 3;
    }
  }

  static std::string printable(char c) {
    return (c >= 0x20 && c < 0x7f) ? std::string(1, c) : fmt::format("\\x{:02x}", static_cast<unsigned char>(c));
  }

  void truncated(const std::string& what) const {
    if (!quiet_) warn_cut(std::nullopt, what);
  }

  void read_definitions() {
    bool first = true;
    while (true) {
      const std::uint8_t* h = file().need(3);
      if (!h) break;
      const char type = static_cast<char>(h[2]);
      if (type == 'A' || type == 'D' || type == 'L' || type == 'C' || type == 'S' || type == 'O' || type == 'R') break;
      std::uint16_t size = 0;
      const std::uint8_t* p = message(size);
      if (!p) break;
      if (type == 'B') {
        if (!first) fail("a flag-bits ('B') message after the first message: expected it first or not at all");
        if (size < 40) fail(fmt::format("a flag-bits ('B') message of {} bytes: expected 40", size));
        const std::uint8_t* incompat = p + 8;
        if (incompat[0] & ~1u)
          fail(fmt::format("incompatible flag bits 0x{:02x} set: this reader knows only bit 0 (data appended)",
                           incompat[0]));
        for (int i = 1; i < 8; ++i)
          if (incompat[i]) fail(fmt::format("incompatible flag byte {} is 0x{:02x}: expected 0", i, incompat[i]));
        if (incompat[0] & 1u)
          for (int i = 0; i < 3; ++i) appended_[static_cast<std::size_t>(i)] = load_le<std::uint64_t>(p + 16 + 8 * i);
      } else if (type == 'F') {
        const std::string_view text(reinterpret_cast<const char*>(p), size);
        const std::size_t colon = text.find(':');
        if (colon == std::string_view::npos || colon == 0)
          fail("a format ('F') message without 'name:': expected \"name:type field;...\"");
        std::string name(text.substr(0, colon));
        format_offset_[name] = message_offset_;
        format_text_[name] = std::string(text.substr(colon + 1));
      } else if (type != 'I' && type != 'M' && type != 'P' && type != 'Q') {
        fail(fmt::format("unknown message type '{}' in the definitions: expected B, F, I, M, P or Q", printable(type)));
      }
      first = false;
    }
  }

  const Format& resolve(const std::string& name, int depth = 0) {
    if (auto it = formats_.find(name); it != formats_.end()) return it->second;
    if (depth > 16) fail(fmt::format("format '{}' nests deeper than 16 levels: a loop?", clipped(name)));
    const auto text = format_text_.find(name);
    if (text == format_text_.end())
      fail(fmt::format("format '{}' is used but no 'F' message defines it", clipped(name)));
    const std::uint64_t used_at = message_offset_;
    message_offset_ = format_offset_[name];  // errors below name the definition
    Format f;
    std::size_t pos = 0;
    const std::string& s = text->second;
    while (pos < s.size()) {
      std::size_t semi = s.find(';', pos);
      if (semi == std::string::npos) semi = s.size();
      const std::string_view item(s.data() + pos, semi - pos);
      pos = semi + 1;
      if (item.empty()) continue;
      const std::size_t space = item.find(' ');
      if (space == std::string_view::npos)
        fail(fmt::format("format '{}': field '{}' has no name: expected \"type name\"", clipped(name), clipped(item)));
      std::string_view type = item.substr(0, space);
      Field field;
      field.name = std::string(item.substr(space + 1));
      if (const std::size_t bracket = type.find('['); bracket != std::string_view::npos) {
        // "type[N]", N from 1: an array of N elements.
        const std::string_view n =
            type.back() == ']' ? type.substr(bracket + 1, type.size() - bracket - 2) : std::string_view();
        field.count = 0;
        for (char c : n) {
          if (c < '0' || c > '9' || field.count > 65535) {
            field.count = 0;
            break;
          }
          field.count = field.count * 10 + static_cast<std::size_t>(c - '0');
        }
        if (field.count == 0)
          fail(fmt::format("format '{}': bad array size in '{}': expected type[N] with N from 1 to 65535",
                           clipped(name), clipped(item)));
        type = type.substr(0, bracket);
      }
      if (const auto basic = basic_type(type)) {
        field.kind = basic->first;
        field.size = basic->second;
      } else {
        field.kind = Kind::nested;
        field.size = resolve(std::string(type), depth + 1).size;
      }
      field.offset = f.size;
      f.size += field.size * field.count;
      if (f.size > 65535) fail(fmt::format("format '{}' is larger than a message can be", clipped(name)));
      if (!field.name.starts_with("_padding")) f.unpadded = f.size;
      f.fields.push_back(std::move(field));
    }
    message_offset_ = used_at;
    return formats_.emplace(name, std::move(f)).first->second;
  }

  void choose() {
    const std::string& path = SinkStream::path();
    auto defined = [&](std::string_view t) { return format_text_.count(std::string(t)) > 0; };
    std::string listing;
    for (const TopicInfo& t : kTopics)
      if (defined(t.name))
        listing += fmt::format("{}{} ({})", listing.empty() ? "" : ", ", t.name, t.raw ? "raw" : "processed");
    if (listing.empty()) listing = "none";
    if (!options().topic.empty()) {
      topic_ = options().topic;
      info_ = topic_info(topic_);
      if (!info_)
        throw Error(
            fmt::format("{}: --topic {}: not a gyro topic gyrocal reads; expected one of sensor_gyro, "
                        "sensor_gyro_fifo, sensor_combined, vehicle_imu, vehicle_angular_velocity "
                        "(in this log: {})",
                        path, clipped(topic_), listing));
      if (!defined(topic_))
        throw Error(fmt::format("{}: --topic {}: the log does not hold this topic; its gyro topics are: {}", path,
                                topic_, listing));
    } else {
      // The first raw topic logged, else the first defined.
      for (const TopicInfo& t : kTopics)
        if (t.raw && defined(t.name) && subscribed_.count(t.name)) {
          info_ = &t;
          break;
        }
      for (const TopicInfo& t : kTopics)
        if (!info_ && t.raw && defined(t.name)) info_ = &t;
      if (!info_)
        throw Error(fmt::format(
            "{}: the log holds no raw gyro topic (sensor_gyro, sensor_gyro_fifo); its gyro topics are: {}. A "
            "processed topic was calibrated by PX4, and a calibration from it calibrates that calibration: choose one "
            "with --topic only if that is what you mean, or log sensor_gyro at the sensor's rate",
            path, listing));
      topic_ = std::string(info_->name);
    }
    instance_ = options().instance < 0 ? 0 : options().instance;
    set_topic(topic_, false);
    format_ = &resolve(topic_);
    const Format& f = *format_;
    // Each field read is bound once, here: its element type and count checked, so that a message
    // is read only inside the bytes its format gives the field.
    auto bind = [&](const Format& fmt_of, std::string_view topic, std::string_view n, std::size_t count,
                    std::initializer_list<Kind> kinds, bool optional = false) -> const Field* {
      const Field* field = fmt_of.find(n);
      if (!field && optional) return nullptr;
      const bool kind_ok = field && std::find(kinds.begin(), kinds.end(), field->kind) != kinds.end();
      if (field && kind_ok && field->count == count) return field;
      std::string wanted;
      for (Kind k : kinds) wanted += fmt::format("{}{}", wanted.empty() ? "" : " or ", kind_name(k));
      const std::string dims = count > 1 ? fmt::format("[{}]", count) : std::string();
      throw_at_offset(
          path, format_offset_[std::string(topic)],
          fmt::format("format {}: {}: expected {} {}{}: the topic's layout is not one this reader knows", topic,
                      field ? fmt::format("field {} is {}{}", n, kind_name(field->kind),
                                          field->count > 1 ? fmt::format("[{}]", field->count) : std::string())
                            : fmt::format("no field {}", n),
                      wanted, n, dims));
    };
    const Field* sample = f.find("timestamp_sample");
    clock_ = "timestamp_sample, the time the sensor was read (us since boot)";
    if (topic_ == "sensor_combined" || !sample) {
      sample = f.find("timestamp");
      clock_ = topic_ == "sensor_combined" ? "timestamp, the gyro's sample time (us since boot)"
                                           : "timestamp (us since boot; the topic has no timestamp_sample)";
    }
    t_ = bind(f, topic_, sample ? sample->name : "timestamp", 1, kNumber);
    bool accel = false, temp = false;
    switch (info_->layout) {
      case GyroLayout::sample:
        for (int i = 0; i < 3; ++i) gyro_[i] = bind(f, topic_, std::string(1, "xyz"[i]), 1, kReal);
        temp_ = bind(f, topic_, "temperature", 1, kReal, true);
        temp = temp_ != nullptr;
        if (defined("sensor_accel") && subscribed_instances_.count({"sensor_accel", instance_})) {
          accel_format_ = &resolve("sensor_accel");
          for (int i = 0; i < 3; ++i)
            accel_xyz_[i] = bind(*accel_format_, "sensor_accel", std::string(1, "xyz"[i]), 1, kReal);
          accel = true;
        }
        break;
      case GyroLayout::fifo:
        for (int i = 0; i < 3; ++i) gyro_[i] = bind(f, topic_, std::string(1, "xyz"[i]), 32, kInt16);
        dt_ = bind(f, topic_, "dt", 1, kNumber);
        scale_ = bind(f, topic_, "scale", 1, kNumber);
        samples_ = bind(f, topic_, "samples", 1, kNumber);
        break;
      case GyroLayout::vector:
        if (info_->name == "sensor_combined") {
          gyro_[0] = bind(f, topic_, "gyro_rad", 3, kFloat);
          accel_ = bind(f, topic_, "accelerometer_m_s2", 3, kFloat, true);
          accel = accel_ != nullptr;
        } else {
          gyro_[0] = bind(f, topic_, "xyz", 3, kFloat);
        }
        break;
      case GyroLayout::delta_angle:
        gyro_[0] = bind(f, topic_, "delta_angle", 3, kFloat);
        dt_ = bind(f, topic_, "delta_angle_dt", 1, kNumber);
        accel_ = bind(f, topic_, "delta_velocity", 3, kFloat, true);
        dv_dt_ = accel_ ? bind(f, topic_, "delta_velocity_dt", 1, kNumber, true) : nullptr;
        accel = accel_ && dv_dt_;
        if (!accel) accel_ = nullptr;
        break;
    }
    set_columns({accel, temp});
    std::string others;
    for (const TopicInfo& t : kTopics)
      if (defined(t.name) && t.name != topic_)
        others += fmt::format("{}{} ({})", others.empty() ? "" : ", ", t.name, t.raw ? "raw" : "processed");
    notify(
        options(),
        fmt::format("{}: PX4 ULog: reading {} instance {} ({}){}; time from {}; gx,gy,gz converted from rad/s to "
                    "deg/s{}{}",
                    path, topic_, instance_, info_->what, options().topic.empty() ? ", the raw gyro topic" : "", clock_,
                    !accel                                     ? ""
                    : info_->layout == GyroLayout::delta_angle ? "; ax,ay,az from delta_velocity / delta_velocity_dt"
                    : accel_format_ != nullptr ? fmt::format("; ax,ay,az (m/s^2) from sensor_accel instance {}, its "
                                                             "latest sample at each gyro sample",
                                                             instance_)
                                               : "; ax,ay,az in m/s^2",
                    others.empty() ? "" : "; also in the log: " + others + " (choose with --topic)"));
    if (!info_->raw)
      notify(options(), fmt::format("{}: warning: {} is {}: a calibration from it calibrates what PX4's own "
                                    "calibration left, not the sensor (sensor_gyro is the raw topic)",
                                    path, topic_, info_->what));
  }

  // One message; false at the end of the file.
  bool step() override {
    std::uint16_t size = 0;
    const std::uint8_t* p = message(size);
    if (!p) return false;
    switch (message_type_) {
      case 'A': {
        if (size < 3) fail("a subscription ('A') message of fewer than 3 bytes");
        const int multi = p[0];
        const std::uint16_t id = load_le<std::uint16_t>(p + 1);
        std::string name(reinterpret_cast<const char*>(p + 3), size - 3u);
        if (!format_text_.count(name))
          fail(fmt::format("a subscription to '{}', which no 'F' message defines", clipped(name)));
        subscriptions_[id] = {name, multi};
        messages_.try_emplace({name, multi}, 0);
        if (name == topic_ && multi == instance_) selected_.insert(id);
        if (accel_format_ && name == "sensor_accel" && multi == instance_) accel_ids_.insert(id);
        break;
      }
      case 'R':
        if (size >= 3) {
          const std::uint16_t id = load_le<std::uint16_t>(p + 1);
          subscriptions_.erase(id);
          selected_.erase(id);
          accel_ids_.erase(id);
        }
        break;
      case 'D': {
        if (size < 2) fail("a data ('D') message of fewer than 2 bytes");
        const std::uint16_t id = load_le<std::uint16_t>(p);
        const auto sub = subscriptions_.find(id);
        if (sub == subscriptions_.end())
          fail(fmt::format("data for msg_id {}, which no 'A' message subscribed: expected a subscription first", id));
        ++messages_[sub->second];
        if (selected_.count(id)) decode(p + 2, size - 2u);
        if (accel_ids_.count(id)) accel_sample(p + 2, size - 2u);
        break;
      }
      case 'O':
        if (size >= 2) {
          ++dropouts_;
          dropout_ms_ += load_le<std::uint16_t>(p);
        }
        break;
      case 'L':
      case 'C':
      case 'S':
      case 'I':
      case 'M':
      case 'P':
      case 'Q':
        break;
      case 'F':
        fail("a format ('F') message in the data section: expected every format before the first subscription");
      default:
        fail(
            fmt::format("unknown message type '{}': expected one of A, D, L, C, S, O, R, I, M, P, Q (is the file "
                        "corrupt here?)",
                        printable(message_type_)));
    }
    return true;
  }

  // The message's time in us since boot, refused when it is not one.
  double time_us(const std::uint8_t* d) const {
    const double t = t_->value(d);
    if (!(t >= 0 && t < kMaxTimeUs))
      fail(fmt::format("{} {} is {}: expected a time in us since boot, from 0 to 2^53", topic_, t_->name,
                       t_->kind == Kind::i64   ? fmt::format("{}", load_le<std::int64_t>(d + t_->offset))
                       : t_->kind == Kind::u64 ? fmt::format("{}", load_le<std::uint64_t>(d + t_->offset))
                                               : fmt::format("{}", t)));
    return t;
  }

  void decode(const std::uint8_t* d, std::size_t n) {
    const Format& f = *format_;
    if (n < f.unpadded || n > f.size)
      fail(fmt::format("a {} message of {} bytes: expected {} (its format, less trailing padding){}", topic_, n,
                       f.unpadded, f.size != f.unpadded ? fmt::format(" to {}", f.size) : std::string()));
    const double t_us = time_us(d);
    double g[3], a[3] = {NAN, NAN, NAN};
    double temp = temp_ ? temp_->value(d) : NAN;
    const auto where = [this] { return this->where(); };
    if (info_->layout == GyroLayout::fifo) {
      const double samples = samples_->value(d);
      const int count = samples >= 1 && samples <= 32 ? static_cast<int>(samples) : 0;
      const double dt_us = dt_->value(d);
      const double scale = scale_->value(d);
      if (count < 1 || count != samples) fail(fmt::format("sensor_gyro_fifo: {} samples, expected 1 to 32", samples));
      if (!(dt_us > 0) || !std::isfinite(dt_us)) fail(fmt::format("sensor_gyro_fifo: dt {} us, expected > 0", dt_us));
      // timestamp_sample is the newest sample's; the others are dt apart before it.
      for (int s = 0; s < count; ++s) {
        for (int i = 0; i < 3; ++i) g[i] = scale * gyro_[i]->value(d, static_cast<std::size_t>(s));
        sink().add((t_us - (count - 1 - s) * dt_us) / 1e6, g, nullptr, NAN, where);
      }
      return;
    }
    if (info_->layout == GyroLayout::sample) {
      for (int i = 0; i < 3; ++i) g[i] = gyro_[i]->value(d);
      if (accel_format_) {
        if (!have_accel_) {
          if (pending_.size() >= kMaxPending)
            fail(
                fmt::format("{} sensor_gyro samples and not one of sensor_accel instance {}: the accelerometer "
                            "promised by the subscriptions is not logged with the gyro",
                            kMaxPending, instance_));
          pending_.push_back({t_us, {g[0], g[1], g[2]}, temp, message_offset_});
          return;
        }
        sink().add(t_us / 1e6, g, last_accel_, temp, where);
        return;
      }
    } else {
      for (int i = 0; i < 3; ++i) g[i] = gyro_[0]->value(d, static_cast<std::size_t>(i));
    }
    if (accel_)
      for (int i = 0; i < 3; ++i) a[i] = accel_->value(d, static_cast<std::size_t>(i));
    if (info_->layout == GyroLayout::delta_angle) {
      const double dt_us = dt_->value(d);
      if (!(dt_us > 0)) fail(fmt::format("vehicle_imu: delta_angle_dt {} us, expected > 0", dt_us));
      for (double& v : g) v /= dt_us * 1e-6;
      if (accel_) {
        const double dv_us = dv_dt_->value(d);
        if (!(dv_us > 0)) fail(fmt::format("vehicle_imu: delta_velocity_dt {} us, expected > 0", dv_us));
        for (double& v : a) v /= dv_us * 1e-6;
      }
    }
    sink().add(t_us / 1e6, g, accel_ ? a : nullptr, temp, where);
  }

  static constexpr std::size_t kMaxPending = 4096;

  void accel_sample(const std::uint8_t* d, std::size_t n) {
    const Format& f = *accel_format_;
    if (n < f.unpadded || n > f.size)
      fail(fmt::format("a sensor_accel message of {} bytes: expected {} (its format, less trailing padding)", n,
                       f.unpadded));
    for (int i = 0; i < 3; ++i) last_accel_[i] = accel_xyz_[i]->value(d);
    have_accel_ = true;
    for (const PendingGyro& g : pending_) {  // the samples before the first accelerometer sample
      const std::uint64_t at = g.offset;
      sink().add(g.t_us / 1e6, g.g, last_accel_, g.temp,
                 [at] { return fmt::format("byte offset {} ('D' message)", at); });
    }
    pending_.clear();
  }

  void finish() override {
    if (!pending_.empty())
      throw Error(
          fmt::format("{}: sensor_accel instance {} is subscribed but never logged, and its ax,ay,az "
                      "columns cannot be filled",
                      path(), instance_));
    const std::string& path = SinkStream::path();
    std::string instances;
    for (const auto& [key, count] : messages_)
      if (key.first == topic_) {
        instances += fmt::format("{}{} ({} messages)", instances.empty() ? "" : ", ", key.second, count);
      }
    if (dropouts_)
      notify(options(), fmt::format("{}: warning: {} dropouts ('O' messages), {:g} ms in all: the logger lost data "
                                    "there, and the samples around them are further apart",
                                    path, dropouts_, dropout_ms_));
    if (sink().total() == 0) {
      std::string logged;
      for (const TopicInfo& t : kTopics) {
        std::size_t n = 0;
        for (const auto& [key, count] : messages_)
          if (key.first == t.name) n += count;
        if (n)
          logged +=
              fmt::format("{}{} ({} messages, {})", logged.empty() ? "" : ", ", t.name, n, t.raw ? "raw" : "processed");
      }
      throw Error(fmt::format("{}: no {} instance {} data in the log{}; gyro topics with data: {}", path, topic_,
                              instance_,
                              instances.empty() ? std::string(" (the topic is defined but never logged)")
                                                : "; its instances: " + instances + " (choose with --instance)",
                              logged.empty() ? std::string("none") : logged + " (choose with --topic)"));
    }
    notify(options(), fmt::format("{}: read {} samples of {} instance {}{}", path, sink().total(), topic_, instance_,
                                  instances.find(',') != std::string::npos ? "; its instances: " + instances : ""));
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_ulog(const std::string& path, const LogReadOptions& options) {
  return std::make_unique<ULogStream>(path, options);
}

}  // namespace gyrocal::internal
