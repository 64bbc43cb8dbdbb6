// Linux Industrial I/O (IIO): a gyro's buffered samples read from /dev/iio:deviceN as the kernel
// lays them out, described by the device's sysfs folder (the kernel's sysfs-bus-iio ABI):
//   scan_elements/in_CHANNEL_en, _index, _type ("le:s16/16>>0": endianness, sign, bits, storage
//   bits, shift), in_anglvel_scale (rad/s per count), in_accel_scale (m/s^2 per count),
//   in_temp_scale (milli deg C per count), their optional _offset (added before the scale), and
//   the in_timestamp channel (ns). A per-axis in_anglvel_x_scale wins over the shared one.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "gyrocal/acquire/lines.hpp"

namespace gyrocal {

struct IioChannel {
  enum class Kind { gyro, accel, temp, timestamp };
  Kind kind = Kind::gyro;
  int axis = 0;  // x, y, z
  std::string name;
  unsigned index = 0, bits = 0, storage_bytes = 0, shift = 0, repeat = 1;
  bool is_signed = true, big_endian = false;
  double scale = 1, offset = 0;  // physical = (value + offset) * scale, in deg/s, m/s^2, deg C or s
  std::size_t at = 0;            // its byte offset in a scan
};

struct IioLayout {
  std::vector<IioChannel> channels;  // the enabled channels, by index
  std::size_t scan_bytes = 0;
  bool has_accel = false, has_temp = false, has_timestamp = false;
  std::string describe() const;  // "in_anglvel_x le:s16/16>>0 at 0, ..."
};

// The layout of a device's enabled channels; with enable, the gyro, accelerometer, temperature and
// timestamp channels that are off are switched on first (the files must be writable). Throws Error
// naming the file when the folder is not an IIO device with the three gyro channels.
IioLayout read_iio_layout(const std::string& sysfs_dir, bool enable);

// One scan (layout.scan_bytes bytes) as a sample.
LiveSample decode_iio_scan(const IioLayout& layout, const unsigned char* scan);

// Writes value to the device's buffer/enable (returns false when it cannot).
bool set_iio_buffer(const std::string& sysfs_dir, bool on);

}  // namespace gyrocal
