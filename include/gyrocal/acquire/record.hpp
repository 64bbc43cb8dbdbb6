// gyrocal record: a sensor read live from a serial port (or a pty, a FIFO), its lines parsed
// (acquire/lines.hpp) and written as a gyrocal log as they arrive. What was received is the
// user's data: the log is flushed at least every second and kept, marked partial, whatever ends
// the recording (a signal, the device gone, a full disk). docs/recording.md.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "gyrocal/acquire/lines.hpp"

namespace gyrocal {

// Told of a recording as it goes (gyrocal guide): every call comes from the recording's thread.
class RecordObserver {
 public:
  virtual ~RecordObserver() = default;
  // The device's declarations (its header, "Fs: N"), at the first sample.
  virtual void start(const std::vector<std::string>& declarations) = 0;
  // Each sample, once written to the log's buffer (t_s: the log's t).
  virtual void sample(double t_s, const LiveSample& sample) = 0;
  // About every 100 ms of the host's time, and after each batch of bytes.
  virtual void idle() {}
  // Non-empty: end the recording now, for this reason; complete() says whether it is complete.
  virtual std::string stop() const { return {}; }
  virtual bool complete() const { return true; }
};

struct RecordOptions {
  LineOptions lines;
  int baud = 115200;                   // set on a terminal device; ignored on a FIFO or a file
  double seconds = 0;                  // the length to record, by the samples' time; 0: until stopped
  double rate_hz = 0;                  // the declared rate, for lines that carry no time
  std::string send;                    // written once to the port after its first line or 2 s of silence
  double flush_s = 1.0;                // the longest the received samples wait in memory
  RecordObserver* observer = nullptr;  // told of every sample; may end the recording
  void validate() const;
};

struct RecordSummary {
  StreamFormat format = StreamFormat::automatic;
  std::string source;  // an IIO device's layout; empty for lines (format names them)
  std::size_t samples = 0;
  std::size_t dropped = 0;   // samples missing by the stream's sequence numbers
  std::size_t restarts = 0;  // sequence numbers that went back (the device restarted)
  std::size_t banner_lines = 0, corrupt_lines = 0, unnamed_lines = 0;
  double span_s = 0;                      // the log's first to last t
  double achieved_rate_hz = 0;            // samples per second of the host's clock while they arrived
  std::string clock;                      // where t comes from
  double clock_rate_hz = 0;               // the declared rate t was counted at (0: the device's or the host's time)
  std::vector<std::string> declarations;  // what the device declared (its header, "Fs: N")
  std::string end;                        // what ended the recording
  bool partial = true;                    // false only when the length asked for was recorded
  bool write_failed = false;              // the log could not be written on (a full disk): it holds what it has
};

// The baud rates a terminal device takes.
bool supported_baud(int baud);

// Records from port into the log out_path (refused if it exists: a recording never replaces a
// file; "-" is standard output), until options.seconds, the device's end (EOF, EIO), a signal
// (SIGINT, SIGTERM, SIGHUP) or a failed write. The log is created at the first sample. Throws
// Error when the port cannot be opened or no sample arrived; otherwise returns what happened.
RecordSummary record_port(const std::string& port, const std::string& out_path, const RecordOptions& options);

// The same from a Linux IIO device: its sysfs folder (the channels are enabled and the buffer
// started, and stopped again at the end) and its character device node (/dev/iio:deviceN).
RecordSummary record_iio(const std::string& sysfs_dir,
                         const std::string& node,
                         const std::string& out_path,
                         const RecordOptions& options);

// "\n", "\r", "\t" and "\\" in text as the bytes they name (for --send).
std::string unescape(const std::string& text);

}  // namespace gyrocal
