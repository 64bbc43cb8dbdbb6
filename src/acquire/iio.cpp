// Linux IIO buffered samples (include/gyrocal/acquire/iio.hpp).
#include "gyrocal/acquire/iio.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"

namespace gyrocal {

namespace fs = std::filesystem;

namespace {

constexpr double kDegPerRad = 180.0 / kPi;

// A sysfs attribute's text without its line break; empty when the file is absent.
std::string attribute(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return {};
  std::string s;
  std::getline(in, s);
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

double number_attribute(const fs::path& p, double fallback) {
  const std::string s = attribute(p);
  if (s.empty()) return fallback;
  const std::optional<double> v = parse_finite(s);
  if (!v) throw Error(fmt::format("{}: '{}' is not a number", printable(p.string()), printable(s)));
  return *v;
}

// "le:s16/16>>0", "be:u12/16>>4", "le:s16/16X3>>0" (a repeated channel)
void parse_type(const std::string& text, const fs::path& file, IioChannel& c) {
  unsigned bits = 0, storage = 0, shift = 0, repeat = 1;
  char endian[3] = {}, sign = 0;
  const int got = std::sscanf(text.c_str(), "%2[bl]e:%c%u/%u>>%u", endian, &sign, &bits, &storage, &shift);
  const int got_repeat =
      got == 5 ? 0
               : std::sscanf(text.c_str(), "%2[bl]e:%c%u/%uX%u>>%u", endian, &sign, &bits, &storage, &repeat, &shift);
  if ((got != 5 && got_repeat != 6) || (sign != 's' && sign != 'u') || bits == 0 || bits > storage ||
      (storage != 8 && storage != 16 && storage != 32 && storage != 64) || shift + bits > storage || repeat == 0 ||
      repeat > 16)
    throw Error(
        fmt::format("{}: '{}' is not an IIO scan type (as le:s16/16>>0)", printable(file.string()), printable(text)));
  c.big_endian = endian[0] == 'b';
  c.is_signed = sign == 's';
  c.bits = bits;
  c.storage_bytes = storage / 8;
  c.shift = shift;
  c.repeat = repeat;
}

}  // namespace

std::string IioLayout::describe() const {
  std::string s;
  for (const IioChannel& c : channels)
    s += fmt::format("{}{} {}e:{}{}/{}>>{} at byte {}", s.empty() ? "" : ", ", c.name, c.big_endian ? 'b' : 'l',
                     c.is_signed ? 's' : 'u', c.bits, 8 * c.storage_bytes, c.shift, c.at);
  return s + fmt::format("; {} bytes a scan", scan_bytes);
}

IioLayout read_iio_layout(const std::string& sysfs_dir, bool enable) {
  const fs::path dir(sysfs_dir), scan = dir / "scan_elements";
  if (!fs::is_directory(scan))
    throw Error(
        fmt::format("{}: no scan_elements folder: not an IIO device with a buffer (a folder of "
                    "/sys/bus/iio/devices/)",
                    printable(sysfs_dir)));
  struct Want {
    const char* name;
    IioChannel::Kind kind;
    int axis;
    const char* scale_group;
  };
  const Want wants[] = {
      {"anglvel_x", IioChannel::Kind::gyro, 0, "anglvel"}, {"anglvel_y", IioChannel::Kind::gyro, 1, "anglvel"},
      {"anglvel_z", IioChannel::Kind::gyro, 2, "anglvel"}, {"accel_x", IioChannel::Kind::accel, 0, "accel"},
      {"accel_y", IioChannel::Kind::accel, 1, "accel"},    {"accel_z", IioChannel::Kind::accel, 2, "accel"},
      {"temp", IioChannel::Kind::temp, 0, "temp"},         {"timestamp", IioChannel::Kind::timestamp, 0, ""}};
  IioLayout layout;
  int gyros = 0;
  for (const Want& w : wants) {
    const fs::path en = scan / fmt::format("in_{}_en", w.name);
    if (!fs::exists(en)) continue;
    if (attribute(en) != "1") {
      if (!enable) continue;
      std::ofstream out(en);
      if (!(out << "1\n") || !out.flush())
        throw Error(fmt::format("{}: cannot enable the channel (root, or a udev rule for the device, can)",
                                printable(en.string())));
    }
    IioChannel c;
    c.kind = w.kind;
    c.axis = w.axis;
    c.name = fmt::format("in_{}", w.name);
    const fs::path index = scan / fmt::format("in_{}_index", w.name), type = scan / fmt::format("in_{}_type", w.name);
    // The kernel numbers a buffer's channels 0, 1, ...: an index that is none cannot place one.
    const double at = number_attribute(index, -1);
    if (!(at >= 0 && at < 4096 && at == std::floor(at)))
      throw Error(fmt::format("{}: '{}' is not a channel index (0 to 4095)", printable(index.string()),
                              printable(attribute(index))));
    c.index = static_cast<unsigned>(at);
    parse_type(attribute(type), type, c);
    if (w.kind == IioChannel::Kind::timestamp) {
      c.scale = 1e-9;  // ns
      layout.has_timestamp = true;
    } else {
      const std::string g = w.scale_group;
      const double unit = w.kind == IioChannel::Kind::gyro ? kDegPerRad : w.kind == IioChannel::Kind::temp ? 1e-3 : 1.0;
      const double shared = number_attribute(dir / fmt::format("in_{}_scale", g), 1.0);
      c.scale = number_attribute(dir / fmt::format("in_{}_scale", w.name), shared) * unit;
      const double shared_offset = number_attribute(dir / fmt::format("in_{}_offset", g), 0.0);
      c.offset = number_attribute(dir / fmt::format("in_{}_offset", w.name), shared_offset);
      gyros += w.kind == IioChannel::Kind::gyro;
      layout.has_accel |= w.kind == IioChannel::Kind::accel;
      layout.has_temp |= w.kind == IioChannel::Kind::temp;
    }
    layout.channels.push_back(c);
  }
  if (gyros != 3)
    throw Error(fmt::format("{}: {} of the gyro channels in_anglvel_x, _y, _z are enabled: the three are needed{}",
                            printable(sysfs_dir), gyros, enable ? "" : " (gyrocal record enables them)"));
  // The kernel's layout: by index, each element at a multiple of its own size, the scan padded to
  // the largest.
  std::sort(layout.channels.begin(), layout.channels.end(),
            [](const IioChannel& a, const IioChannel& b) { return a.index < b.index; });
  std::size_t at = 0, largest = 1;
  for (IioChannel& c : layout.channels) {
    at = (at + c.storage_bytes - 1) / c.storage_bytes * c.storage_bytes;
    c.at = at;
    at += c.storage_bytes * c.repeat;
    largest = std::max<std::size_t>(largest, c.storage_bytes);
  }
  layout.scan_bytes = (at + largest - 1) / largest * largest;
  return layout;
}

LiveSample decode_iio_scan(const IioLayout& layout, const unsigned char* scan) {
  LiveSample s;
  s.has_accel = layout.has_accel;
  for (const IioChannel& c : layout.channels) {
    std::uint64_t raw = 0;
    for (unsigned b = 0; b < c.storage_bytes; ++b) {
      const unsigned byte = c.big_endian ? b : c.storage_bytes - 1 - b;
      raw = raw << 8 | scan[c.at + byte];
    }
    raw >>= c.shift;
    const std::uint64_t mask = c.bits == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << c.bits) - 1;
    raw &= mask;
    std::int64_t value = 0;
    if (c.is_signed && c.bits < 64 && (raw >> (c.bits - 1)) != 0)
      value = -static_cast<std::int64_t>((~raw & mask) + 1);
    else
      value = static_cast<std::int64_t>(raw);
    const double physical = (static_cast<double>(value) + c.offset) * c.scale;
    switch (c.kind) {
      case IioChannel::Kind::gyro:
        s.gyro_dps[c.axis] = physical;
        break;
      case IioChannel::Kind::accel:
        s.accel_mps2[c.axis] = physical;
        break;
      case IioChannel::Kind::temp:
        s.temp_c = physical;
        break;
      case IioChannel::Kind::timestamp:
        s.t_s = physical;
        break;
    }
  }
  return s;
}

bool set_iio_buffer(const std::string& sysfs_dir, bool on) {
  std::ofstream out(fs::path(sysfs_dir) / "buffer" / "enable");
  return static_cast<bool>(out << (on ? "1\n" : "0\n")) && static_cast<bool>(out.flush());
}

}  // namespace gyrocal
