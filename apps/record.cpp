// gyrocal record: a sensor on a serial port, written as a gyrocal log as it arrives.
#include "gyrocal/acquire/record.hpp"

#include <cmath>
#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/text.hpp"

#include "common.hpp"

namespace gyrocal::cli {

void add_device_flags(CLI::App* cmd, DeviceFlags& f) {
  CLI::Option* port =
      cmd->add_option("--port", f.port, "The serial device, e.g. /dev/ttyACM0 or /dev/ttyUSB0 (a FIFO is read too)");
  CLI::Option* iio = cmd->add_option("--iio", f.iio,
                                     "A Linux IIO device's sysfs folder, e.g. /sys/bus/iio/devices/iio:device0: its "
                                     "buffered gyro, accelerometer, temperature and timestamp channels");
  cmd->add_option("--iio-node", f.iio_node, "The IIO device's character device (default /dev/ and the folder's name)")
      ->needs(iio);
  port->excludes(iio);
  cmd->add_option("--baud", f.o.baud, "The port's baud rate (bit/s)")->capture_default_str();
  cmd->add_option("--format", f.format,
                  "The lines: auto (told from the lines), gyrocal, csv, i2cdevlib, adafruit, sparkfun or tomisuarez")
      ->capture_default_str();
  cmd->add_option("--rate-hz", f.o.rate_hz,
                  "The device's sample rate (Hz) for lines without a time: t = sample number / rate (without it, "
                  "the rate the sketch declared, or the host's receive time)")
      ->check(positive_finite());
  cmd->add_option("--columns", f.columns,
                  "A CSV without a header: its columns in order, e.g. temp,ax,ay,az,gx,gy,gz (t, gx, gy, gz, ax, ay, "
                  "az, temp; - skips one)");
  cmd->add_option("--lsb-per-dps", f.o.lines.lsb_per_dps, "The gyro's counts per deg/s, for lines in counts")
      ->check(positive_finite());
  cmd->add_option("--accel-lsb-per-g", f.o.lines.accel_lsb_per_g,
                  "The accelerometer's counts per g (9.80665 m/s^2), for lines in counts")
      ->check(positive_finite());
  cmd->add_option("--temp-lsb-per-c", f.o.lines.temp_lsb_per_c,
                  "A temperature column in counts: temp_c = counts / this + --temp-offset-c")
      ->check(positive_finite());
  cmd->add_option("--temp-offset-c", f.o.lines.temp_offset_c, "See --temp-lsb-per-c (deg C)")->check(finite_number());
  cmd->add_option("--send", f.o.send,
                  "Text to send once the device has spoken (or after 2 s of silence), for a sketch that waits for "
                  "a key; \\n, \\r and \\t are the bytes they name");
}

const std::string& DeviceFlags::prepare(const std::string& verb) {
  o.lines.format = kStreamFormats.parse(format);
  if (!columns.empty()) o.lines.columns = split_list(columns);
  if (port.empty() == iio.empty()) throw_usage(verb + " reads one device: give --port or --iio");
  if (!iio.empty() && iio_node.empty()) iio_node = "/dev/" + std::filesystem::path(iio).filename().string();
  return iio.empty() ? port : iio_node;
}

RecordSummary DeviceFlags::record(const std::string& out) const {
  return iio.empty() ? record_port(port, out, o) : record_iio(iio, iio_node, out, o);
}

void print_record_summary(const std::string& out_path, const RecordSummary& s) {
  std::FILE* out = summary();
  fmt::print(out, "{}: {} samples over {:.3f} s ({}), {}\n", printable(out_path), s.samples, s.span_s,
             s.source.empty() ? std::string(kStreamFormats.name(s.format)) + " lines" : s.source,
             s.partial ? "partial" : "complete");
  fmt::print(out, "  ended by {}\n", s.end);
  fmt::print(out, "  achieved rate {:.2f} Hz by the host's clock; {} dropped (by sequence number), {} restarts\n",
             s.achieved_rate_hz, s.dropped, s.restarts);
  fmt::print(out, "  skipped: {} banner lines, {} corrupt lines{}\n", s.banner_lines, s.corrupt_lines,
             s.unnamed_lines > 0 ? fmt::format(", {} lines of numbers without --columns", s.unnamed_lines) : "");
  fmt::print(out, "  {}\n", s.clock);
  if (s.clock_rate_hz > 0 && s.samples > 100 && std::abs(s.achieved_rate_hz / s.clock_rate_hz - 1) > 0.05)
    warn(
        fmt::format("{}: the samples arrived at {:.4g} Hz by the host's clock, not the {:g} Hz that t counts: the "
                    "log's times are off by that ratio; give the device's true rate with --rate-hz",
                    printable(out_path), s.achieved_rate_hz, s.clock_rate_hz));
  if (s.write_failed) throw Error(fmt::format("{}: {}; what was received before is kept", printable(out_path), s.end));
}

void add_record(CLI::App& app) {
  struct Flags {
    DeviceFlags device;
    std::string out;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "record",
      "Record a sensor from a serial port (a USB serial adapter, an Arduino, a pty) or a Linux IIO device as a gyrocal "
      "log, written as it "
      "arrives: gyrocal's own stream, CSV, or the lines of the common sketches (i2cdevlib, Adafruit, SparkFun, "
      "tomisuarez2's). Ctrl-C, the device unplugged or a full disk keep what was received, marked partial");
  add_device_flags(cmd, f->device);
  cmd->add_option("--out", f->out, "The log to write (never an existing file; - for standard output)")->required();
  cmd->add_option("--seconds", f->device.o.seconds,
                  "Record this long (s, by the samples' time); without it, until Ctrl-C")
      ->check(positive_finite());
  cmd->callback([f] {
    const std::string& source = f->device.prepare("record");
    check_paths({source}, {f->out});
    info(fmt::format("recording {} into {}: Ctrl-C ends it and keeps what was received", printable(source),
                     printable(f->out)));
    print_record_summary(f->out, f->device.record(f->out));
  });
}

}  // namespace gyrocal::cli
