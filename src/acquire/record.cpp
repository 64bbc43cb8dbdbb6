// gyrocal record (include/gyrocal/acquire/record.hpp): the port in raw mode, its lines, the log
// written as it arrives.
#include "gyrocal/acquire/record.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>
#include <utility>

#include "gyrocal/acquire/iio.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/number_text.hpp"
#include "gyrocal/core/signals.hpp"
#include "gyrocal/core/text.hpp"

namespace gyrocal {

namespace {

using Clock = std::chrono::steady_clock;

constexpr std::array<std::pair<int, speed_t>, 17> kBauds{{{1200, B1200},
                                                          {2400, B2400},
                                                          {4800, B4800},
                                                          {9600, B9600},
                                                          {19200, B19200},
                                                          {38400, B38400},
                                                          {57600, B57600},
                                                          {115200, B115200},
                                                          {230400, B230400},
                                                          {460800, B460800},
                                                          {500000, B500000},
                                                          {576000, B576000},
                                                          {921600, B921600},
                                                          {1000000, B1000000},
                                                          {1500000, B1500000},
                                                          {2000000, B2000000},
                                                          {3000000, B3000000}}};

// The port, opened without becoming the controlling terminal; a terminal is put in raw mode at the
// baud rate (8 data bits, no parity, one stop bit), its pending input dropped.
int open_port(const std::string& path, int baud) {
  // A FIFO or a file is only read (open for writing too, a FIFO would never see its end); a FIFO's
  // open waits for its writer.
  struct stat st {};
  const bool plain = ::stat(path.c_str(), &st) == 0 && (S_ISFIFO(st.st_mode) || S_ISREG(st.st_mode));
  const int fd_read = plain ? ::open(path.c_str(), O_RDONLY | O_NOCTTY | O_CLOEXEC)
                            : ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_read >= 0 && plain) ::fcntl(fd_read, F_SETFL, ::fcntl(fd_read, F_GETFL) | O_NONBLOCK);
  if (fd_read < 0)
    throw Error(fmt::format("{}: cannot open the port: {}{}", printable(path), std::strerror(errno),
                            errno == EACCES ? " (add yourself to the group that owns it, often dialout, and log in "
                                              "again; docs/recording.md)"
                                            : ""));
  if (::isatty(fd_read) == 1) {
    termios t{};
    if (::tcgetattr(fd_read, &t) != 0) throw Error(fmt::format("{}: {}", printable(path), std::strerror(errno)));
    ::cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cc[VMIN] = 0;
    t.c_cc[VTIME] = 0;
    for (const auto& [rate, speed] : kBauds)
      if (rate == baud) {
        ::cfsetispeed(&t, speed);
        ::cfsetospeed(&t, speed);
      }
    if (::tcsetattr(fd_read, TCSANOW, &t) != 0)
      throw Error(fmt::format("{}: cannot set {} baud: {}", printable(path), baud, std::strerror(errno)));
    ::tcflush(fd_read, TCIFLUSH);
  }
  return fd_read;
}

// The log, created at its first sample with its header; samples wait in memory at most flush_s.
class LogWriter {
 public:
  LogWriter(std::string path, double flush_s) : path_(std::move(path)), flush_s_(flush_s) {}
  ~LogWriter() {
    if (fd_ > 1) ::close(fd_);
  }
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  bool open() const { return fd_ >= 0; }
  bool failed() const { return failed_; }
  const std::string& error() const { return error_; }

  void start(const std::string& header, bool accel, bool temp) {
    fd_ = path_ == "-" ? 1 : ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd_ < 0) throw Error(fmt::format("{}: cannot create the log: {}", printable(path_), std::strerror(errno)));
    accel_ = accel;
    temp_ = temp;
    buffer_ = header;
    buffer_ += std::string("t,gx,gy,gz") + (accel ? ",ax,ay,az" : "") + (temp ? ",temp" : "") + "\n";
    header_lines_ = count_lines(0, buffer_.size());
    flush(true);
  }

  void add(double t_s, const LiveSample& s) {
    append_rounded(buffer_, t_s, 1e-6);
    for (int i = 0; i < 3; ++i) buffer_ += ',', append_number(buffer_, s.gyro_dps[i]);
    if (accel_)
      for (int i = 0; i < 3; ++i) buffer_ += ',', append_number(buffer_, s.has_accel ? s.accel_mps2[i] : 0.0);
    if (temp_) buffer_ += ',', append_number(buffer_, std::isfinite(s.temp_c) ? s.temp_c : 0.0);
    buffer_ += '\n';
    if (buffer_.size() > (1u << 16)) flush(false);
  }

  // Writes what waits when forced, when it is large, or when it has waited flush_s.
  void flush(bool force) {
    if (fd_ < 0 || failed_ || buffer_.empty()) return;
    const Clock::time_point now = Clock::now();
    if (!force && buffer_.size() <= (1u << 16) && std::chrono::duration<double>(now - last_).count() < flush_s_) return;
    std::size_t at = 0;
    while (at < buffer_.size()) {
      const ssize_t n = ::write(fd_, buffer_.data() + at, buffer_.size() - at);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        failed_ = true;
        error_ = std::strerror(n < 0 ? errno : ENOSPC);
        // The file keeps whole lines only: a line cut by the failed write is taken back.
        const std::size_t whole = buffer_.rfind('\n', at == 0 ? 0 : at - 1);
        const std::size_t keep = whole == std::string::npos || at == 0 ? 0 : whole + 1;
        if (fd_ > 1) (void)::ftruncate(fd_, static_cast<off_t>(written_ + keep));
        samples_kept_ += count_lines(0, keep);
        buffer_.clear();
        return;
      }
      at += static_cast<std::size_t>(n);
    }
    written_ += buffer_.size();
    samples_kept_ += count_lines(0, buffer_.size());
    buffer_.clear();
    if (fd_ > 1) ::fdatasync(fd_);
    last_ = now;
  }

  // The samples the file holds (its data lines).
  std::size_t samples_kept() const { return samples_kept_ > header_lines_ ? samples_kept_ - header_lines_ : 0; }

  // The last line: what ended the recording (best effort after a failed write).
  void finish(const std::string& comment) {
    if (fd_ < 0) return;
    flush(true);
    if (failed_) return;
    append_comment(buffer_, comment);
    flush(true);
  }

 private:
  std::string path_;
  double flush_s_;
  int fd_ = -1;
  bool accel_ = false, temp_ = false, failed_ = false;
  std::string buffer_, error_;
  std::size_t written_ = 0, samples_kept_ = 0, header_lines_ = 0;  // bytes and lines in the file
  Clock::time_point last_ = Clock::now();
  std::size_t count_lines(std::size_t from, std::size_t to) const {
    return static_cast<std::size_t>(
        std::count(buffer_.begin() + static_cast<long>(from), buffer_.begin() + static_cast<long>(to), '\n'));
  }
};

// The samples' t: the device's, a declared rate's, or the host's receive time.
struct TimeBase {
  int source = 0;  // 0 undecided, 1 device, 2 declared rate, 3 host
  double rate_hz = 0, t0 = 0;
  Clock::time_point host0;
  std::string describe(const std::string& port) const {
    if (source == 1) return "clock: the device's own time, from its first sample";
    if (source == 2)
      return fmt::format("clock: sample number / {:g} Hz (the declared rate; the device sends no time)", rate_hz);
    return fmt::format(
        "clock: the host's receive time of each line from {} (the device sends no time and no rate was "
        "declared: USB and scheduler jitter included)",
        printable(port));
  }
};

struct Loop {
  const RecordOptions& o;
  LineParser parser;
  LogWriter log;
  RecordSummary sum;
  TimeBase time;
  std::int64_t last_seq = -1;
  Clock::time_point first_host, last_host;
  std::string port;
  bool done = false;
  std::string source;  // empty for lines: the format is named instead

  void header_and_start(const LiveSample& s) {
    if (std::isfinite(s.t_s)) {
      time.source = 1;
      time.t0 = s.t_s;
    } else if (o.rate_hz > 0 || parser.declared_rate_hz() > 0) {
      time.source = 2;
      time.rate_hz = o.rate_hz > 0 ? o.rate_hz : parser.declared_rate_hz();
    } else {
      time.source = 3;
    }
    time.host0 = Clock::now();
    sum.clock = time.describe(port);
    sum.clock_rate_hz = time.source == 2 ? time.rate_hz : 0;
    std::string header;
    append_comment(header, source.empty() ? fmt::format("gyrocal record from {} at {} baud, {} lines", printable(port),
                                                        o.baud, kStreamFormats.name(parser.format()))
                                          : fmt::format("gyrocal record from {}, {}", printable(port), source));
    append_comment(header, sum.clock);
    std::string declared;
    for (const std::string& d : parser.declarations()) declared += (declared.empty() ? "" : " ") + d;
    if (!declared.empty()) append_comment(header, "declared: " + declared);
    log.start(header, s.has_accel, std::isfinite(s.temp_c));
    if (o.observer) o.observer->start(parser.declarations());
  }

  // The observer's end, if it asks for one.
  bool observer_stops() {
    if (!o.observer) return false;
    const std::string why = o.observer->stop();
    if (why.empty()) return false;
    sum.partial = !o.observer->complete();
    sum.end = why;
    done = true;
    return true;
  }

  void sample(const LiveSample& s) {
    if (!log.open()) header_and_start(s);
    const Clock::time_point now = Clock::now();
    double t = 0;
    if (time.source == 1) t = s.t_s - time.t0;
    if (time.source == 2) t = static_cast<double>(sum.samples) / time.rate_hz;
    if (time.source == 3) t = std::chrono::duration<double>(now - time.host0).count();
    if (o.seconds > 0 && t >= o.seconds - 1e-9) {  // a clock in microseconds reaches S to its rounding
      sum.partial = false;
      sum.end = fmt::format("the {:g} s asked for", o.seconds);
      done = true;
      return;
    }
    if (s.seq >= 0) {
      if (last_seq >= 0 && s.seq - last_seq > 1) sum.dropped += static_cast<std::size_t>(s.seq - last_seq - 1);
      if (last_seq >= 0 && s.seq <= last_seq) ++sum.restarts;
      last_seq = s.seq;
    }
    if (sum.samples == 0) first_host = now;
    last_host = now;
    sum.span_s = t;
    ++sum.samples;
    log.add(t, s);
    if (o.observer) {
      o.observer->sample(t, s);
      (void)observer_stops();
    }
  }

  void line(std::string_view text) {
    LiveSample s;
    if (parser.parse(text, s) == LineKind::sample) sample(s);
  }
};

}  // namespace

bool supported_baud(int baud) {
  for (const auto& b : kBauds)
    if (b.first == baud) return true;
  return false;
}

void RecordOptions::validate() const {
  lines.validate();
  if (!supported_baud(baud))
    throw_usage(fmt::format("--baud {}: not a rate a serial port takes (9600 to 3000000, as 115200)", baud));
  if (!(seconds >= 0) || !std::isfinite(seconds)) throw_usage("--seconds (s) must be 0 or more");
  if (!(rate_hz >= 0) || !std::isfinite(rate_hz)) throw_usage("--rate-hz (Hz) must be positive");
}

std::string unescape(const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '\\' || i + 1 == text.size()) {
      out += text[i];
      continue;
    }
    const char c = text[++i];
    out += c == 'n' ? '\n' : c == 'r' ? '\r' : c == 't' ? '\t' : c;
  }
  return out;
}

namespace {

// The recording: bytes from fd until the end, each batch handed to consume(pending, loop), which
// takes what it can of pending (whole lines, whole scans) and leaves the rest.
template <class Consume>
RecordSummary run(int fd,
                  const std::string& port,
                  const std::string& out_path,
                  const RecordOptions& o,
                  const std::string& source,
                  Consume consume) {
  Loop loop{o, LineParser(o.lines), LogWriter(out_path, o.flush_s), {}, {}, -1, {}, {}, port, false, source};
  const SignalStop stop;
  std::string pending;
  bool sent = o.send.empty(), any_line = false;
  const Clock::time_point opened = Clock::now();
  char buf[4096];
  while (!loop.done) {
    if (stop.signal() != 0) {
      loop.sum.end = fmt::format("signal {} ({})", stop.signal(), strsignal(stop.signal()));
      break;
    }
    if (!sent && (any_line || Clock::now() - opened > std::chrono::seconds(2))) {
      const std::string bytes = unescape(o.send);
      if (::write(fd, bytes.data(), bytes.size()) < 0) {
        // a read-only FIFO takes nothing: said in the summary's end if nothing comes
      }
      sent = true;
    }
    if (o.observer) {
      o.observer->idle();
      if (loop.observer_stops()) break;
    }
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, 100);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) {
      loop.log.flush(false);
      continue;
    }
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) {
      loop.sum.end = n == 0 ? "the device closed the port (end of file)"
                            : fmt::format("the device went away ({})", std::strerror(errno));
      break;
    }
    pending.append(buf, static_cast<std::size_t>(n));
    any_line |= consume(pending, loop);
    loop.log.flush(false);
    if (loop.log.failed()) {
      loop.sum.end = "the log could not be written: " + loop.log.error();
      loop.sum.write_failed = true;
      break;
    }
  }
  ::close(fd);
  RecordSummary& sum = loop.sum;
  sum.format = loop.parser.format();
  sum.banner_lines = loop.parser.banner_lines();
  sum.corrupt_lines = loop.parser.corrupt_lines();
  sum.unnamed_lines = loop.parser.numeric_lines_without_columns();
  sum.declarations = loop.parser.declarations();
  const double host_s = std::chrono::duration<double>(loop.last_host - loop.first_host).count();
  sum.achieved_rate_hz = sum.samples > 1 && host_s > 0 ? static_cast<double>(sum.samples - 1) / host_s : 0;
  loop.log.finish(fmt::format("{}: {} samples, {} dropped; ended by {}", sum.partial ? "partial" : "complete",
                              sum.samples, sum.dropped, sum.end));
  if (loop.log.failed() && !sum.write_failed) {
    sum.write_failed = true;
    sum.end += "; then the log could not be written: " + loop.log.error();
  }
  if (sum.write_failed)
    sum.end +=
        fmt::format(" (the log holds the first {} of the {} samples received)", loop.log.samples_kept(), sum.samples);
  if (sum.samples == 0)
    throw Error(fmt::format("{}: no sample arrived before {} ({} banner lines, {} corrupt{}); nothing written",
                            printable(port), sum.end, sum.banner_lines, sum.corrupt_lines,
                            sum.unnamed_lines > 0
                                ? fmt::format(", {} lines of numbers without --columns: a device that printed its "
                                              "header before the port was opened prints it again if asked, as "
                                              "gyrocal's sketch does on --send h",
                                              sum.unnamed_lines)
                                : ""));
  sum.source = source;
  return sum;
}

void refuse_existing(const std::string& out_path) {
  struct stat st {};
  if (out_path != "-" && ::lstat(out_path.c_str(), &st) == 0)
    throw_usage(
        fmt::format("{} exists: gyrocal record never replaces a file; give another --out", printable(out_path)));
}

}  // namespace

RecordSummary record_port(const std::string& port, const std::string& out_path, const RecordOptions& o) {
  o.validate();
  refuse_existing(out_path);
  const int fd = open_port(port, o.baud);
  return run(fd, port, out_path, o, "", [](std::string& pending, Loop& loop) {
    std::size_t from = 0;
    bool any = false;
    for (std::size_t nl = pending.find('\n'); nl != std::string::npos && !loop.done; nl = pending.find('\n', from)) {
      loop.line(std::string_view(pending).substr(from, nl - from));
      from = nl + 1;
      any = true;
    }
    pending.erase(0, from);
    if (pending.size() > (1u << 16)) pending.clear();  // no line break in 64 KiB: not a line format
    return any;
  });
}

RecordSummary record_iio(const std::string& sysfs_dir,
                         const std::string& node,
                         const std::string& out_path,
                         const RecordOptions& o) {
  o.validate();
  refuse_existing(out_path);
  const IioLayout layout = read_iio_layout(sysfs_dir, true);
  if (!set_iio_buffer(sysfs_dir, true))
    throw Error(fmt::format("{}/buffer/enable: cannot start the buffer (root, or a udev rule for the device, can)",
                            printable(sysfs_dir)));
  struct BufferOff {  // the buffer stopped again whatever ends the recording
    const std::string& dir;
    ~BufferOff() { (void)set_iio_buffer(dir, false); }
  } off{sysfs_dir};
  const int fd = open_port(node, o.baud);
  return run(fd, node, out_path, o, "IIO " + layout.describe(), [&layout](std::string& pending, Loop& loop) {
    std::size_t at = 0;
    for (; at + layout.scan_bytes <= pending.size() && !loop.done; at += layout.scan_bytes)
      loop.sample(decode_iio_scan(layout, reinterpret_cast<const unsigned char*>(pending.data() + at)));
    pending.erase(0, at);
    return at > 0;
  });
}

}  // namespace gyrocal
