// ArduPilot DataFlash (.bin), from ArduPilot's libraries/AP_Logger/LogStructure.h: packed
// little-endian records, each "A3 95", a type byte and the fields its FMT record (type 128)
// defines by format letters; FMTU and UNIT records, where a log has them, give the units.
#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <map>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {

constexpr std::uint8_t kHead1 = 0xA3, kHead2 = 0x95, kFmtType = 128;

// The FMT record (LogStructure.h, log_Format): the 3-byte head, then type, length, name[4],
// format[16] and columns[64].
struct FmtLayout {
  static constexpr std::size_t kType = 3, kLength = 4, kName = 5, kFormat = 9, kColumns = 25, kBytes = 89;
};

// Bytes of each format letter (LogStructure.h); 0 for a letter it does not define.
std::size_t letter_size(char c) {
  switch (c) {
    case 'b':
    case 'B':
    case 'M':
      return 1;
    case 'h':
    case 'H':
    case 'c':
    case 'C':
    case 'g':
      return 2;
    case 'i':
    case 'I':
    case 'f':
    case 'e':
    case 'E':
    case 'L':
    case 'n':
      return 4;
    case 'q':
    case 'Q':
    case 'd':
      return 8;
    case 'N':
      return 16;
    case 'Z':
    case 'a':
      return 64;
    default:
      return 0;
  }
}

double letter_value(const std::uint8_t* p, char c) {
  switch (c) {
    case 'b':
      return static_cast<std::int8_t>(p[0]);
    case 'B':
    case 'M':
      return p[0];
    case 'h':
      return load_le<std::int16_t>(p);
    case 'H':
      return load_le<std::uint16_t>(p);
    case 'c':
      return load_le<std::int16_t>(p) * 0.01;
    case 'C':
      return load_le<std::uint16_t>(p) * 0.01;
    case 'i':
      return load_le<std::int32_t>(p);
    case 'I':
      return load_le<std::uint32_t>(p);
    case 'e':
      return load_le<std::int32_t>(p) * 0.01;
    case 'E':
      return load_le<std::uint32_t>(p) * 0.01;
    case 'L':
      return load_le<std::int32_t>(p) * 1e-7;
    case 'f':
      return load_le<float>(p);
    case 'd':
      return load_le<double>(p);
    case 'q':
      return static_cast<double>(load_le<std::int64_t>(p));
    case 'Q':
      return static_cast<double>(load_le<std::uint64_t>(p));
    case 'g': {  // IEEE half precision
      const unsigned h = load_le<std::uint16_t>(p);
      const int e = static_cast<int>((h >> 10) & 0x1f);
      const double m = h & 0x3ff;
      const double v = e == 0 ? std::ldexp(m, -24) : e == 31 ? (m ? NAN : INFINITY) : std::ldexp(m + 1024, e - 25);
      return (h & 0x8000) ? -v : v;
    }
    default:
      return NAN;
  }
}

// The letters of text columns, and of the numbers the reader takes as values.
bool text_letter(char c) { return c == 'n' || c == 'N' || c == 'Z'; }
bool number_letter(char c) { return letter_size(c) != 0 && !text_letter(c) && c != 'a'; }

std::string fixed_text(const std::uint8_t* p, std::size_t n) {
  std::size_t len = 0;
  while (len < n && p[len]) ++len;
  return std::string(reinterpret_cast<const char*>(p), len);
}

struct MessageFormat {
  std::string name, format;
  std::vector<std::string> columns;
  std::vector<std::size_t> offsets;  // of each column, from the record's start (after the 3-byte head)
  std::size_t length = 0;            // of the whole record
  // Found once, at the definition: what the record is to this reader, and where its columns are.
  enum class Role { other, unit, fmtu, gyro } role = Role::other;
  int time_us = -1, sample_us = -1, instance = -1, gyro[3] = {-1, -1, -1}, accel[3] = {-1, -1, -1}, temp = -1;
  int column(std::string_view n) const {
    for (std::size_t i = 0; i < columns.size(); ++i)
      if (columns[i] == n) return static_cast<int>(i);
    return -1;
  }
  // The column named n when its format letter is one `accept` takes, else -1.
  int column_of(std::string_view n, bool (*accept)(char)) const {
    const int c = column(n);
    return c >= 0 && accept(format[static_cast<std::size_t>(c)]) ? c : -1;
  }
  // A text column of a record, read at its own letter's size.
  std::string text(const std::uint8_t* p, int c) const {
    const std::size_t i = static_cast<std::size_t>(c);
    return fixed_text(p + offsets[i], letter_size(format[i]));
  }
};

class DataFlashStream final : public FileReader {
 public:
  DataFlashStream(const std::string& path, const LogReadOptions& read_options)
      : FileReader(path, read_options, {}, {"log", "record", "the log"}) {
    name_ = read_options.topic.empty() ? "IMU" : read_options.topic;
    if (name_ != "IMU" && name_ != "IMU2" && name_ != "IMU3" && name_ != "GYR")
      throw Error(
          fmt::format("{}: --topic {}: not a gyro message gyrocal reads from a DataFlash log; expected IMU "
                      "(with --instance), IMU2, IMU3 or GYR",
                      path, clipped(name_)));
    // Old logs name the second and third IMU IMU2 and IMU3; newer ones have one IMU with an
    // instance column I.
    instance_ = read_options.instance >= 0 ? read_options.instance : 0;
    if (name_ == "IMU2" || name_ == "IMU3") {
      const int implied = name_ == "IMU2" ? 1 : 2;
      if (read_options.instance >= 0 && read_options.instance != implied)
        throw Error(fmt::format("{}: --topic {} is instance {}, not --instance {}", path, name_, implied,
                                read_options.instance));
      instance_ = implied;
    }
    set_topic(name_, false);
    const bool imu = name_ != "GYR";
    set_columns({imu, imu});
    notify(options(), fmt::format("{}: ArduPilot DataFlash: reading {} instance {}{}; time from {}; gx,gy,gz converted "
                                  "from rad/s to deg/s{}",
                                  path, name_, instance_, read_options.topic.empty() ? " (the IMU message)" : "",
                                  imu ? "TimeUS (us since boot)" : "SampleUS, the sensor's sample time (us since boot)",
                                  imu ? "; ax,ay,az (AccX..Z) in m/s^2, temp (T) in deg C" : ""));
    if (imu)
      notify(options(), fmt::format("{}: note: ArduPilot logs IMU after its own gyro offsets (INS_GYROFFS_*) and its "
                                    "low-pass (INS_GYRO_FILTER); a GYR stream (INS_RAW_LOG_OPT) is the sensor's raw "
                                    "output",
                                    path));
  }

 private:
  std::string name_;
  int instance_ = 0;
  std::array<const MessageFormat*, 256> formats_{};
  std::vector<std::unique_ptr<MessageFormat>> owned_;
  std::map<char, std::string> units_;             // UNIT: id -> label
  std::map<std::uint8_t, std::string> unit_ids_;  // FMTU: type -> unit ids per column
  std::map<std::string, std::size_t> counts_;     // records per message name, at the end
  std::array<std::size_t, 256> type_counts_{};    // records per type, as they are read
  std::map<int, std::size_t> instances_;          // records of our message per instance
  std::uint64_t record_offset_ = 0;
  std::uint64_t skipped_ = 0, first_skip_ = 0;
  bool units_checked_ = false;

  [[noreturn]] void fail(const std::string& what) const { FileReader::fail(record_offset_, what); }

  // Finds the next record head of a known type from the current offset, counting what it skips.
  bool resync() {
    const std::uint64_t from = file().offset();
    while (true) {
      const std::uint8_t* p = file().need(3);
      if (!p) {
        const std::size_t rest = file().available();
        if (rest) file().skip(rest);
        skipped_ += file().offset() - from;
        return false;
      }
      if (p[0] == kHead1 && p[1] == kHead2 && (formats_[p[2]] || p[2] == kFmtType)) break;
      file().skip(1);
    }
    skipped_ += file().offset() - from;
    return true;
  }

  bool step() override {
    record_offset_ = file().offset();
    const std::uint8_t* h = file().need(3);
    if (!h) {
      if (file().available()) truncated(fmt::format("a record head ({} bytes)", file().available()));
      return false;
    }
    if (h[0] != kHead1 || h[1] != kHead2) {
      if (skipped_ == 0) first_skip_ = record_offset_;
      if (!resync()) return false;
      return true;
    }
    const std::uint8_t type = h[2];
    std::size_t length = type == kFmtType ? FmtLayout::kBytes : (formats_[type] ? formats_[type]->length : 0);
    if (length == 0)
      fail(fmt::format("a record of type {}, which no FMT record before it defines: expected FMT first", type));
    const std::uint8_t* p = file().need(length);
    if (!p) {
      truncated(
          fmt::format("a {} record of {} bytes", type == kFmtType ? std::string("FMT") : formats_[type]->name, length));
      return false;
    }
    if (type == kFmtType) {
      define(p);
    } else {
      const MessageFormat& f = *formats_[type];
      ++type_counts_[type];
      if (f.role == MessageFormat::Role::unit) {
        const std::size_t id = f.offsets[static_cast<std::size_t>(f.column("Id"))];
        units_[static_cast<char>(p[id])] = f.text(p, f.column("Label"));
      } else if (f.role == MessageFormat::Role::fmtu) {
        const std::size_t ft = f.offsets[static_cast<std::size_t>(f.column("FmtType"))];
        unit_ids_[p[ft]] = f.text(p, f.column("UnitIds"));
      } else if (f.role == MessageFormat::Role::gyro) {
        decode(f, type, p);
      }
    }
    file().skip(length);
    return true;
  }

  void define(const std::uint8_t* p) {
    auto f = std::make_unique<MessageFormat>();
    const std::uint8_t type = p[FmtLayout::kType];
    f->length = p[FmtLayout::kLength];
    f->name = fixed_text(p + FmtLayout::kName, FmtLayout::kFormat - FmtLayout::kName);
    f->format = fixed_text(p + FmtLayout::kFormat, FmtLayout::kColumns - FmtLayout::kFormat);
    const std::string columns = fixed_text(p + FmtLayout::kColumns, FmtLayout::kBytes - FmtLayout::kColumns);
    std::size_t start = 0;
    while (start <= columns.size()) {
      std::size_t comma = columns.find(',', start);
      if (comma == std::string::npos) comma = columns.size();
      f->columns.push_back(columns.substr(start, comma - start));
      start = comma + 1;
    }
    if (type == kFmtType) {
      if (f->length != FmtLayout::kBytes)
        fail(fmt::format("the FMT record defines FMT as {} bytes: expected {}", f->length, FmtLayout::kBytes));
      return;
    }
    std::size_t at = 3;
    for (char c : f->format) {
      const std::size_t n = letter_size(c);
      if (n == 0)
        fail(fmt::format("FMT of {} (type {}): unknown format letter '{}' in '{}'", clipped(f->name), type,
                         std::string(1, c), clipped(f->format)));
      f->offsets.push_back(at);
      at += n;
    }
    if (at != f->length)
      fail(fmt::format("FMT of {} (type {}): format '{}' is {} bytes, the record says {}: a corrupt definition",
                       clipped(f->name), type, clipped(f->format), at, f->length));
    if (f->columns.size() != f->format.size())
      fail(fmt::format("FMT of {} (type {}): {} columns for {} format letters", clipped(f->name), type,
                       f->columns.size(), f->format.size()));
    // A role is taken only by a definition whose columns have the letters the reader reads them by.
    auto byte_letter = [](char c) { return c == 'b' || c == 'B'; };
    if (f->name == "UNIT" && f->column_of("Id", byte_letter) >= 0 && f->column_of("Label", text_letter) >= 0)
      f->role = MessageFormat::Role::unit;
    if (f->name == "FMTU" && f->column_of("FmtType", byte_letter) >= 0 && f->column_of("UnitIds", text_letter) >= 0)
      f->role = MessageFormat::Role::fmtu;
    if (f->name == name_ || (name_ == "IMU" && (f->name == "IMU2" || f->name == "IMU3"))) {
      f->role = MessageFormat::Role::gyro;
      const MessageFormat& g = *f;
      auto number = [&](const std::string& n) {  // -1 when absent; a column that is not a number is refused
        const int c = g.column(n);
        if (c >= 0 && !number_letter(g.format[static_cast<std::size_t>(c)]))
          fail(fmt::format("FMT of {} (type {}): column {} has format letter '{}': expected a number", g.name, type, n,
                           g.format[static_cast<std::size_t>(c)]));
        return c;
      };
      f->time_us = number("TimeUS");
      f->sample_us = number("SampleUS");
      f->instance = number("I");
      for (int i = 0; i < 3; ++i) {
        f->gyro[i] = number(std::string("Gyr") + "XYZ"[i]);
        f->accel[i] = number(std::string("Acc") + "XYZ"[i]);
      }
      f->temp = number("T");
    }
    if (const MessageFormat* old = formats_[type]) {  // a redefinition: the old name keeps its count
      counts_[old->name] += type_counts_[type];
      type_counts_[type] = 0;
    }
    formats_[type] = f.get();
    owned_.push_back(std::move(f));
  }

  double value(const MessageFormat& f, const std::uint8_t* p, int column) const {
    return letter_value(p + f.offsets[static_cast<std::size_t>(column)], f.format[static_cast<std::size_t>(column)]);
  }

  void check_units(const MessageFormat& f, std::uint8_t type, int gyro) {
    units_checked_ = true;
    const auto ids = unit_ids_.find(type);
    if (ids == unit_ids_.end()) {
      notify(options(), fmt::format("{}: the log has no FMTU units for {}: rad/s and m/s^2 as ArduPilot documents them",
                                    path(), f.name));
      return;
    }
    const std::size_t g = static_cast<std::size_t>(gyro);
    if (g >= ids->second.size()) return;
    const auto unit = units_.find(ids->second[g]);
    // LogStructure.h has written the unit as "rad/s" and, in older logs, "radians/second".
    if (unit != units_.end() && unit->second != "rad/s" && unit->second != "radians/second")
      fail(fmt::format("{}.{} is in '{}' by its FMTU and UNIT records: expected rad/s", f.name, f.columns[g],
                       clipped(unit->second)));
  }

  void decode(const MessageFormat& f, std::uint8_t type, const std::uint8_t* p) {
    int instance = f.name == "IMU2" ? 1 : f.name == "IMU3" ? 2 : 0;
    if (f.instance >= 0) {
      const double v = value(f, p, f.instance);
      if (!(v >= 0 && v <= 255 && v == std::floor(v)))
        fail(fmt::format("{}: instance column I is {}: expected a whole number from 0 to 255", f.name, v));
      instance = static_cast<int>(v);
    }
    ++instances_[instance];
    if (instance != instance_) return;
    const int t = name_ == "GYR" && f.sample_us >= 0 ? f.sample_us : f.time_us;
    if (f.gyro[0] < 0 || f.gyro[1] < 0 || f.gyro[2] < 0 || t < 0)
      fail(fmt::format("{} has no {}: expected TimeUS and GyrX, GyrY, GyrZ", f.name,
                       t < 0 ? "TimeUS" : "GyrX, GyrY or GyrZ"));
    if (!units_checked_) check_units(f, type, f.gyro[0]);
    const double g[3] = {value(f, p, f.gyro[0]), value(f, p, f.gyro[1]), value(f, p, f.gyro[2])};
    double a[3] = {NAN, NAN, NAN}, temp = NAN;
    if (name_ != "GYR") {
      if (f.accel[0] < 0 || f.accel[1] < 0 || f.accel[2] < 0 || f.temp < 0)
        fail(fmt::format("{} has no AccX, AccY, AccZ or T", f.name));
      for (int i = 0; i < 3; ++i) a[i] = value(f, p, f.accel[i]);
      temp = value(f, p, f.temp);
    }
    const std::uint64_t at = record_offset_;
    const std::string& name = f.name;
    sink().add(value(f, p, t) / 1e6, g, a, temp, [&] { return fmt::format("byte offset {} ({} record)", at, name); });
  }

  void truncated(const std::string& what) const { warn_cut(std::nullopt, what); }

  void finish() override {
    for (std::size_t type = 0; type < 256; ++type)
      if (formats_[type] && type_counts_[type]) counts_[formats_[type]->name] += type_counts_[type];
    const std::string& path = SinkStream::path();
    if (skipped_)
      notify(options(), fmt::format("{}: warning: skipped {} bytes that are not records, the first at byte offset {} "
                                    "(a corrupt or erased stretch of the log)",
                                    path, skipped_, first_skip_));
    std::string instances;
    for (const auto& [i, n] : instances_)
      instances += fmt::format("{}{} ({} records)", instances.empty() ? "" : ", ", i, n);
    if (sink().total() == 0) {
      std::string names;
      for (const char* n : {"IMU", "IMU2", "IMU3", "GYR"})
        if (counts_.count(n)) names += fmt::format("{}{} ({} records)", names.empty() ? "" : ", ", n, counts_[n]);
      throw Error(fmt::format(
          "{}: no {} instance {} records in the log; {}{}", path, name_, instance_,
          instances.empty() ? "" : "instances of it: " + instances + "; ",
          names.empty() ? "the log has no IMU, IMU2, IMU3 or GYR records" : "gyro messages in the log: " + names));
    }
    std::string also;
    for (const char* n : {"IMU", "IMU2", "IMU3", "GYR"})
      if (counts_.count(n) && n != name_) also += fmt::format("{}{}", also.empty() ? "" : ", ", n);
    notify(options(), fmt::format("{}: read {} samples of {} instance {}{}{}", path, sink().total(), name_, instance_,
                                  instances.find(',') != std::string::npos ? "; instances: " + instances : "",
                                  also.empty() ? "" : "; also in the log: " + also + " (choose with --topic)"));
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_dataflash(const std::string& path, const LogReadOptions& options) {
  return std::make_unique<DataFlashStream>(path, options);
}

}  // namespace gyrocal::internal
