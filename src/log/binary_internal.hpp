// What the binary log readers share: the file read in order through a bounded buffer, the
// samples gathered into blocks of columns in gyrocal's units, little- and big-endian loads, the
// decompressors, and the one interface every reader streams through.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/input_file.hpp"
#include "gyrocal/log/log.hpp"

#include "imu_stream.hpp"

namespace gyrocal::internal {

// Little-endian loads (every format here but big-endian CDR).
template <typename T>
inline T load_le(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename T>
inline T load_be(const std::uint8_t* p) {
  std::uint8_t b[sizeof(T)];
  for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
  T v;
  std::memcpy(&v, b, sizeof v);
  return v;
}

// A file read front to back: the bytes at the current offset are viewed with need(), consumed with
// skip(). The file is mapped, and the pages left more than 8 MiB behind are given back, so that
// memory stays bounded however long the file; where it cannot be mapped it is read through a
// buffer that holds the largest record. A view stays valid until the reading has moved 8 MiB past
// it. A pipe or FIFO is first taken whole into its InputFile's temporary file: the readers look
// at a file's size and end (an MCAP summary, a bag's index).
class ByteFile {
 public:
  explicit ByteFile(const std::string& path);
  ByteFile(const ByteFile&) = delete;
  ByteFile& operator=(const ByteFile&) = delete;
  ~ByteFile();

  // n bytes from the current offset, or nullptr when the file ends first (available() tells how
  // many there are).
  const std::uint8_t* need(std::size_t n);
  std::size_t available();   // bytes left in the file from the current offset
  void skip(std::size_t n);  // n <= what need(n) returned
  void seek(std::uint64_t offset);
  std::uint64_t offset() const { return offset_; }
  std::uint64_t size() const { return size_; }
  const std::string& path() const { return path_; }
  // How far the reading has come: the current offset (the progress through the file).
  std::size_t bytes_read() const { return static_cast<std::size_t>(std::min(offset_, size_)); }

 private:
  std::string path_;
  InputFile in_;
  std::uint64_t size_ = 0;
  std::uint64_t offset_ = 0;  // file offset of buffer_[pos_]
  std::vector<std::uint8_t> buffer_;
  std::size_t pos_ = 0, end_ = 0;
  const std::uint8_t* map_ = nullptr;  // the whole file, or null: read through buffer_
  int map_slot_ = -1;                  // the map in the SIGBUS handler's registry
  std::uint64_t released_ = 0;         // the map's pages before this were given back
  void release_behind();
};

// The columns a stream yields: t, gx, gy, gz, then ax, ay, az and temp when the stream has them.
struct StreamColumns {
  bool accel = false;
  bool temp = false;
  std::vector<std::string> names() const;
};

// Gathers samples into a block in gyrocal's units: t in s, the gyro in deg/s (from rad/s), the
// accelerometer in m/s^2, the temperature in deg C. Refuses a time that does not increase and a
// value that is not finite, naming the file and `where` (the reader's offset and message).
class SampleSink {
 public:
  SampleSink(std::string path, StreamColumns columns) : path_(std::move(path)), columns_(columns) {}
  // Starts a block: cleared, or (append) kept with the new rows to go after its own.
  void begin(RateLog& block, const std::vector<std::string>& names, bool append = false);
  // gyro in rad/s. accel may be null when the stream has none; temp is ignored without one.
  void add(double t_s,
           const double gyro_rad_s[3],
           const double* accel_m_s2,
           double temp_c,
           const std::function<std::string()>& where);
  std::size_t rows() const { return block_ ? block_->rows() - first_row_ : 0; }  // of this block
  std::size_t total() const { return total_; }
  bool full() const { return rows() >= kBlockRows; }
  static constexpr std::size_t kBlockRows = 1 << 15;

 private:
  std::string path_;
  StreamColumns columns_;
  RateLog* block_ = nullptr;
  std::size_t first_row_ = 0;
  double last_t_ = -1e300;
  std::size_t total_ = 0;
};

// "file: byte offset N: message".
[[noreturn]] void throw_at_offset(const std::string& path, std::uint64_t offset, const std::string& message);

// Where a reader is in a file, for its messages: "path: byte offset N: ...".
struct Where {
  std::string_view path;
  std::uint64_t offset = 0;
  [[noreturn]] void fail(const std::string& message) const;
};

// A chunk's compression, as the formats name it (ROS 1 bags: none, bz2, lz4; MCAP: "", lz4, zstd).
enum class Compression { none, bz2, lz4, zstd };
// The compression `name` names (both "" and "none" are none), or nullopt for a name none of them is.
std::optional<Compression> compression_named(std::string_view name);
// The whole of `in` decompressed into exactly `size` bytes in `out`, or an Error naming `where`.
// Compressed blocks claiming more than kMaxChunkBytes are refused before anything is allocated.
// With Compression::none, `out` is a copy of `in`, which must hold `size` bytes.
inline constexpr std::size_t kMaxChunkBytes = std::size_t(512) << 20;
void decompress(Compression compression,
                std::span<const std::uint8_t> in,
                std::size_t size,
                std::vector<std::uint8_t>& out,
                const Where& where);

// Bounds-checked reads, little-endian, from a record's bytes. A read past the end gives 0 (or an
// empty view) and clears ok(); every later read does the same, so a record is read whole and
// checked once at the end.
class ByteCursor {
 public:
  ByteCursor(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  template <typename T>
  T get() {
    if (n_ - at_ < sizeof(T)) return stop(T{});
    const T v = load_le<T>(p_ + at_);
    at_ += sizeof(T);
    return v;
  }
  std::uint8_t u8() { return get<std::uint8_t>(); }
  std::uint16_t u16() { return get<std::uint16_t>(); }
  std::uint32_t u32() { return get<std::uint32_t>(); }
  std::uint64_t u64() { return get<std::uint64_t>(); }
  std::string_view bytes(std::size_t len) {
    if (n_ - at_ < len) return stop(std::string_view{});
    const std::string_view v(reinterpret_cast<const char*>(p_ + at_), len);
    at_ += len;
    return v;
  }
  std::string_view string() { return bytes(u32()); }  // a uint32 length, then the bytes
  bool ok() const { return ok_; }
  std::size_t offset() const { return at_; }  // of the next read, from the start
  std::size_t left() const { return n_ - at_; }
  const std::uint8_t* here() const { return p_ + at_; }

 private:
  const std::uint8_t* p_;
  std::size_t n_, at_ = 0;
  bool ok_ = true;
  template <typename T>
  T stop(T v) {
    ok_ = false;
    at_ = n_;
    return v;
  }
};

// A sensor_msgs/Imu message, decoded.
struct ImuMessage {
  std::int64_t stamp_ns = 0;  // header.stamp
  double gyro_rad_s[3] = {0, 0, 0};
  double accel_m_s2[3] = {0, 0, 0};
  bool gyro_provided = true;  // angular_velocity_covariance[0] != -1
};
// One message of a chunk, decoded where the chunk was unpacked.
struct DecodedImu {
  ImuMessage m;
  std::uint64_t record_time_ns = 0;  // the container's receive time of the message
  std::size_t pos = 0;               // of its record in the uncompressed chunk
};

// What a job holds: a chunk of records to unpack, or one record (outside the chunks) that the
// reader wants handed back in its place in the file.
enum class JobKind { record, chunk };

// A chunk of a bag or MCAP file, read from the file in order and unpacked (decompressed and its
// CRC checked) apart from it, so that several chunks unpack on several cores at once.
struct ChunkJob {
  std::vector<std::uint8_t> bytes;  // as read; after unpack_chunks, the uncompressed records
  Compression compression = Compression::none;
  std::size_t size = 0;            // uncompressed
  std::uint32_t crc = 0;           // CRC-32 of the uncompressed bytes; 0: not checked
  std::uint64_t offset = 0;        // of the chunk's record in the file, for messages
  JobKind kind = JobKind::record;  // a chunk, or another record passed along in order
  bool cut = false;                // the end of the file cuts it short: its last record may be partial
  // What the reader's decoder made of the chunk's records, on the core that unpacked it: the
  // selected messages, then (when not empty) the error that stopped it, a whole message.
  std::vector<DecodedImu> decoded;
  std::string decode_error;
};
// Unpacks the jobs on all cores (the chunks only); when several fail, the error of the first in
// file order is thrown.
using ChunkDecoder = std::function<void(ChunkJob&)>;
void unpack_chunks(std::vector<ChunkJob>& jobs,
                   const std::string& path,
                   const ChunkDecoder* decode = nullptr,
                   unsigned threads = 0);

// The reader's jobs, a batch at a time: up to two per core (of `threads`, 0: all) and 64 MiB of
// uncompressed bytes (at least one) read by `produce`, then unpacked together; handed out in file
// order.
class ChunkQueue {
 public:
  using Produce = std::function<bool(ChunkJob&)>;
  explicit ChunkQueue(std::string path, unsigned threads = 0) : path_(std::move(path)), threads_(threads) {}
  // The next job, its chunk unpacked and (with decode) decoded; null at the end.
  ChunkJob* next(const Produce& produce, const ChunkDecoder* decode = nullptr);
  void reset() {
    jobs_.clear();
    pos_ = 0;
    ended_ = false;
  }

 private:
  std::string path_;
  unsigned threads_;
  std::vector<ChunkJob> jobs_;
  std::size_t pos_ = 0;
  bool ended_ = false;
};

// The words a reader's messages use: what the file is to its user ("log", "bag", "file"), what
// it is made of ("message", "record"), and where a topic's messages were looked for.
struct ReaderWords {
  const char* container = "file";
  const char* unit = "record";
  const char* searched = "the file";
};

// What every sample reader shares: the sink, the columns, next() as a loop of step() (one record
// or sample; false at the end) until the block is full, then finish(); and the one wording of its
// errors, of a file cut short and of the end.
class SinkStream : public ImuStream {
 public:
  SinkStream(const std::string& path, const LogReadOptions& options, StreamColumns columns, ReaderWords words)
      : path_(path), options_(options), sink_(path, columns), names_(columns.names()), words_(words) {}
  const std::vector<std::string>& names() const override { return names_; }
  bool next(RateLog& block) override {
    if (done_) return false;
    sink_.begin(block, names_, append_mode);
    while (!sink_.full())
      if (!step()) {
        done_ = true;
        finish();
        break;
      }
    return sink_.rows() > 0;
  }

 protected:
  virtual bool step() = 0;
  // At the end: no sample is an error ("the topic has no messages in ..."), else "read N Imu
  // messages" is said.
  virtual void finish();
  // "path: byte offset `at`: what".
  [[noreturn]] void fail(std::uint64_t at, const std::string& what) const { Where{path_, at}.fail(what); }
  const std::string& path() const { return path_; }
  const ReaderWords& words() const { return words_; }
  const LogReadOptions& options() const { return options_; }
  SampleSink& sink() { return sink_; }
  // The columns, once the stream is chosen (before the first next()).
  void set_columns(StreamColumns columns) {
    sink_ = SampleSink(path_, columns);
    names_ = columns.names();
  }

 private:
  std::string path_;
  LogReadOptions options_;
  SampleSink sink_;
  std::vector<std::string> names_;
  ReaderWords words_;
  bool done_ = false;
};

// A sample reader of one file read front to back through a ByteFile.
class FileReader : public SinkStream {
 public:
  FileReader(const std::string& path, const LogReadOptions& options, StreamColumns columns, ReaderWords words)
      : SinkStream(path, options, columns, words), file_(path) {}
  std::size_t bytes_read() const override { return file_.bytes_read(); }
  std::size_t file_size() const override { return static_cast<std::size_t>(file_.size()); }

 protected:
  ByteFile& file() { return file_; }
  const ByteFile& file() const { return file_; }
  // The warning of a file that ends inside `what` (which starts at byte offset `at`, when given):
  // what was read up to there is kept.
  void warn_cut(std::optional<std::uint64_t> at, const std::string& what) const;

 private:
  ByteFile file_;
};

// A reader of chunks whose messages are decoded where the chunks are unpacked (ROS 1 bags, MCAP):
// a step adds the next decoded message through take(), or gets the next job.
class ChunkFileReader : public FileReader {
 public:
  using FileReader::FileReader;

 protected:
  virtual void take(const DecodedImu& message, std::uint64_t chunk_offset) = 0;
  // The next decoded chunk (or an empty job, for a record handled otherwise); null at the end.
  virtual ChunkJob* next_decoded_job() = 0;

 private:
  bool step() final {
    if (job_ && next_decoded_ < job_->decoded.size()) {
      take(job_->decoded[next_decoded_++], job_->offset);
      return true;
    }
    if (job_ && !job_->decode_error.empty()) throw Error(job_->decode_error);
    next_decoded_ = 0;
    job_ = next_decoded_job();
    return job_ != nullptr;
  }
  ChunkJob* job_ = nullptr;  // the decoded chunk being added
  std::size_t next_decoded_ = 0;
};

// CRC-32 (ISO-HDLC, the zlib polynomial 0xEDB88320 reflected), as MCAP's chunks carry it: by
// carry-less multiplication where the CPU has it (x86-64 PCLMULQDQ), else by tables; and bytewise,
// the definition the tests hold both to.
std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0);
std::uint32_t crc32_bytewise(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0);

// ROS 1 serialisation (little-endian, packed): false with `error` set when the bytes are not one.
bool decode_ros1_imu(const std::uint8_t* p, std::size_t n, ImuMessage& m, std::string& error);
// ROS 2 CDR (XCDR1 or XCDR2 plain, either endianness): the same.
bool decode_cdr_imu(const std::uint8_t* p, std::size_t n, ImuMessage& m, std::string& error);

// The clock of a bag's Imu messages, chosen at the first and said once: header.stamp, the driver's
// time of the sample, or (when the driver leaves it 0) the container's receive time, with a
// warning. add() checks every message and gives it to the sink; `receive_ns` < 0 when the record
// has no receive time.
class ImuClock {
 public:
  ImuClock(std::string path, std::string receive_name) : path_(std::move(path)), receive_(std::move(receive_name)) {}
  void add(SampleSink& sink,
           const ImuMessage& m,
           std::int64_t receive_ns,
           const LogReadOptions& options,
           const std::function<std::string()>& where);

 private:
  std::string path_, receive_;
  bool told_ = false, use_receive_ = false;
};

// Which Imu topic a bag reader takes: the one asked for, or the raw one by its name.
struct TopicChoice {
  std::string name;
  std::string type;
  std::size_t messages = 0;  // 0 when the file does not say
};
// Picks among `topics` (all of them, any type) the one `wanted` names, or with none the Imu topic
// whose name says it is raw (…raw…), else the first Imu topic. Refuses a missing topic (listing
// the Imu topics there are) and a topic of another type. `imu_type` is the type's full name.
std::size_t choose_imu_topic(const std::vector<TopicChoice>& topics,
                             const std::string& wanted,
                             const std::string& imu_type,
                             const std::string& path,
                             const LogReadOptions& options);

void notify(const LogReadOptions& options, const std::string& message);

// Nanoseconds as seconds: whole seconds and the fraction converted apart, one rounding each.
inline double seconds_of_ns(std::int64_t ns) {
  const std::int64_t s = ns / 1000000000, rest = ns % 1000000000;
  return static_cast<double>(s) + static_cast<double>(rest) / 1e9;
}

}  // namespace gyrocal::internal
