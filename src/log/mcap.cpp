// MCAP, from the MCAP Format Specification (mcap.dev/spec): the magic "\x89MCAP0\r\n", records of
// uint8 opcode, uint64 length and content (little-endian), chunks uncompressed or compressed with
// lz4 (frame format) or zstd, and a summary section after DataEnd that repeats the schemas and
// channels. The ros2 profile's messages are CDR; sensor_msgs/msg/Imu is decoded as in rosbag2.
#include <algorithm>
#include <fmt/format.h>
#include <map>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {

constexpr std::uint8_t kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
                       kStatistics = 0x0B, kDataEnd = 0x0F;
constexpr std::size_t kMagic = 8;
constexpr std::size_t kMaxRecordBytes = kMaxChunkBytes;

// Bounds-checked reads of a record's content.
struct Cursor {
  const std::uint8_t* p;
  std::size_t n, at = 0;
  bool ok = true;
  template <typename T>
  T get() {
    if (n - at < sizeof(T)) {
      ok = false;
      at = n;
      return T{};
    }
    const T v = load_le<T>(p + at);
    at += sizeof(T);
    return v;
  }
  std::string_view bytes(std::size_t len) {
    if (n - at < len) {
      ok = false;
      at = n;
      return {};
    }
    const std::string_view v(reinterpret_cast<const char*>(p + at), len);
    at += len;
    return v;
  }
  std::string_view string() { return bytes(get<std::uint32_t>()); }
};

struct Channel {
  std::uint16_t schema = 0;
  std::string topic, encoding;
};

class McapStream final : public ChunkFileReader {
 public:
  McapStream(const std::string& path, const LogReadOptions& read_options)
      : ChunkFileReader(path, read_options, {true, false}) {
    file().skip(kMagic);
    if (!read_summary()) {
      notify(options(), fmt::format("{}: warning: the MCAP file has no summary section (a recording that did not "
                                    "close): its channels are read from its records, a first pass over the file",
                                    path));
      file().seek(kMagic);
      scan();
    }
    choose();
    file().seek(kMagic);
  }

 private:
  std::map<std::uint16_t, std::string> schemas_;  // id -> name
  std::map<std::uint16_t, Channel> channels_;
  std::map<std::uint16_t, std::size_t> counts_;
  std::set<std::uint16_t> selected_;
  ChunkQueue queue_{file().path(), options().threads};
  std::vector<std::uint8_t> chunk_;  // the records of the chunk being read
  std::uint64_t chunk_offset_ = 0;
  std::size_t pending_ = 0;
  ImuClock clock_{file().path(), "log_time"};
  ChunkJob handled_;  // the empty job after a message outside any chunk
  bool ended_ = false;
  std::uint64_t data_end_ = 0;  // of a whole file: where its records end (the summary or footer); else 0

  [[noreturn]] void fail(std::uint64_t at, const std::string& what) const { throw_at_offset(file().path(), at, what); }

  void truncated(std::uint64_t at, const std::string& what) {
    notify(options(), fmt::format("{}: warning: the file ends at byte offset {} inside {} that starts at byte offset "
                                  "{} (a recording cut short): read up to the last whole record",
                                  file().path(), file().size(), what, at));
  }

  // The footer's summary section: schemas, channels and statistics. False when there is none.
  bool read_summary() {
    const std::uint64_t size = file().size();
    constexpr std::uint64_t kFooterBytes = 1 + 8 + 20;
    if (size < kMagic + kFooterBytes + kMagic) return false;
    file().seek(size - kMagic - kFooterBytes);
    const std::uint8_t* p = file().need(kFooterBytes + kMagic);
    if (!p || p[0] != kFooter || load_le<std::uint64_t>(p + 1) != 20 ||
        std::memcmp(p + kFooterBytes, "\x89MCAP0\r\n", kMagic) != 0)
      return false;
    // The file is whole: its records end where the summary (or the footer) begins.
    const std::uint64_t summary = load_le<std::uint64_t>(p + 9);
    data_end_ = size - kMagic - kFooterBytes;
    if (summary == 0) return false;
    if (summary < kMagic || summary >= size - kMagic - kFooterBytes)
      fail(size - kMagic - kFooterBytes, fmt::format("the footer's summary_start {} is outside the file", summary));
    data_end_ = summary;
    file().seek(summary);
    while (file().offset() < size - kMagic - kFooterBytes) {
      const std::uint64_t at = file().offset();
      const std::uint8_t* h = file().need(9);
      if (!h) break;
      const std::uint8_t op = h[0];
      const std::uint64_t len = load_le<std::uint64_t>(h + 1);
      if (len > kMaxRecordBytes || len > file().available() - 9)
        fail(at, fmt::format("a summary record of {} bytes in a file of {}", len, size));
      const std::uint8_t* c = file().need(9 + len);
      definition(op, c + 9, static_cast<std::size_t>(len), at);
      if (op == kStatistics) statistics(c + 9, static_cast<std::size_t>(len), at);
      file().skip(9 + len);
    }
    return !channels_.empty();
  }

  void definition(std::uint8_t op, const std::uint8_t* c, std::size_t n, std::uint64_t at) {
    Cursor r{c, n};
    if (op == kSchema) {
      const auto id = r.get<std::uint16_t>();
      const std::string name(r.string());
      if (!r.ok) fail(at, "a Schema record cut short: expected id, name, encoding, data");
      schemas_[id] = name;
    } else if (op == kChannel) {
      Channel ch;
      const auto id = r.get<std::uint16_t>();
      ch.schema = r.get<std::uint16_t>();
      ch.topic = std::string(r.string());
      ch.encoding = std::string(r.string());
      if (!r.ok) fail(at, "a Channel record cut short: expected id, schema_id, topic, message_encoding");
      channels_[id] = std::move(ch);
    }
  }

  void statistics(const std::uint8_t* c, std::size_t n, std::uint64_t at) {
    Cursor r{c, n};
    r.get<std::uint64_t>();  // message_count
    r.get<std::uint16_t>();
    for (int i = 0; i < 4; ++i) r.get<std::uint32_t>();
    r.get<std::uint64_t>();
    r.get<std::uint64_t>();
    const std::uint32_t bytes = r.get<std::uint32_t>();
    Cursor m{c + r.at, std::min<std::size_t>(bytes, n - r.at)};
    while (m.at + 10 <= m.n) {
      const auto id = m.get<std::uint16_t>();
      counts_[id] = static_cast<std::size_t>(m.get<std::uint64_t>());
    }
    if (!r.ok) fail(at, "a Statistics record cut short");
  }

  // The next chunk, or (decode) message outside a chunk, from the file; definitions on the way
  // (when not decoding) are taken in. False at DataEnd or the end of the file.
  bool produce(ChunkJob& job, bool decode) {
    while (!ended_) {
      const std::uint64_t at = file().offset();
      const std::uint8_t* h = file().need(9);
      if (!h) {
        if (file().available()) truncated(at, "a record header");
        break;
      }
      const std::uint8_t op = h[0];
      const std::uint64_t len = load_le<std::uint64_t>(h + 1);
      if (op == kDataEnd || op == kFooter) break;
      // A length beyond what any record may have, or past the data of a whole file (one with its
      // footer), is corrupt; only a file without its footer can have been cut short.
      if (len > kMaxRecordBytes) fail(at, fmt::format("a record of {} bytes: more than a chunk may hold", len));
      if (data_end_ > 0 && at + 9 + len > data_end_)
        fail(at, fmt::format("a record of {} bytes (opcode 0x{:02x}) runs past the end of the data section at byte "
                             "offset {}, in a file with its footer: a corrupt record length",
                             len, op, data_end_));
      if (len > file().available() - 9) {
        truncated(at, fmt::format("a record of {} bytes (opcode 0x{:02x})", len, op));
        break;
      }
      const std::uint8_t* c = file().need(9 + len) + 9;
      const std::size_t n = static_cast<std::size_t>(len);
      bool taken = false;
      if (op == kChunk) {
        Cursor r{c, n};
        r.get<std::uint64_t>();
        r.get<std::uint64_t>();
        const std::uint64_t size = r.get<std::uint64_t>();
        job.crc = r.get<std::uint32_t>();
        job.compression = std::string(r.string());
        const std::uint64_t records = r.get<std::uint64_t>();
        if (!r.ok || records > n - r.at) fail(at, "a Chunk record cut short: expected its header and records");
        if (size > kMaxChunkBytes)
          fail(at, fmt::format("a chunk of {} bytes uncompressed: more than may be read", size));
        if (!job.compression.empty() && job.compression != "lz4" && job.compression != "zstd")
          fail(at, fmt::format("chunk compression '{}': expected none, lz4 or zstd", clipped(job.compression)));
        if (job.compression.empty() && size != records)
          fail(at, fmt::format("an uncompressed chunk of {} bytes that says it holds {}", records, size));
        job.bytes.assign(c + r.at, c + r.at + records);
        job.size = static_cast<std::size_t>(size);
        job.kind = JobKind::chunk;
        taken = true;
      } else if (op == kMessage && decode) {
        job.bytes.assign(c, c + n);
        job.kind = JobKind::record;  // a message outside the chunks
        taken = true;
      } else if (!decode) {
        definition(op, c, n, at);
      } else if (op == kHeader) {
        Cursor r{c, n};
        const std::string profile(r.string()), library(r.string());
        if (r.ok && profile != "ros2")
          notify(options(), fmt::format("{}: MCAP profile '{}' (written by {}): read as ros2, CDR messages",
                                        file().path(), clipped(profile), clipped(library)));
      }
      file().skip(9 + len);
      if (taken) {
        job.offset = at;
        return true;
      }
    }
    ended_ = true;
    return false;
  }

  // Makes the next job current: a chunk's records to walk, or a message outside a chunk (decoded
  // here). False at the end.
  // The next chunk of the first pass (no decoding) made current; false at the end.
  bool next_scan_job() {
    ChunkJob* job = queue_.next([&](ChunkJob& j) { return produce(j, false); });
    if (!job) return false;
    chunk_.swap(job->bytes);
    chunk_offset_ = job->offset;
    pending_ = 0;
    return true;
  }

  // The selected messages of an unpacked chunk, decoded (on a worker: it reads only what choose()
  // fixed). The first record that cannot be read ends it with its message.
  void decode_chunk(ChunkJob& j) const {
    const std::vector<std::uint8_t>& c = j.bytes;
    std::size_t pos = 0;
    j.decoded.reserve(c.size() / 320 + 1);  // a sensor_msgs/Imu record is over 320 bytes
    auto error = [&](std::size_t at, const std::string& what) {
      j.decode_error = fmt::format("{}: byte offset {}: in the chunk, at byte {} of its {} uncompressed bytes: {}",
                                   file().path(), j.offset, at, c.size(), what);
    };
    while (pos < c.size()) {
      if (c.size() - pos < 9) return error(pos, "a record header cut short");
      const std::uint8_t op = c[pos];
      const std::uint64_t len = load_le<std::uint64_t>(c.data() + pos + 1);
      if (len > c.size() - pos - 9) return error(pos, fmt::format("a record of {} bytes runs past the chunk", len));
      const std::size_t start = pos;
      const std::uint8_t* r = c.data() + pos + 9;
      const std::size_t n = static_cast<std::size_t>(len);
      pos += 9 + n;
      if (op != kMessage) continue;
      Cursor m{r, n};
      const auto channel = m.get<std::uint16_t>();
      m.get<std::uint32_t>();
      DecodedImu d;
      d.record_time_ns = m.get<std::uint64_t>();
      m.get<std::uint64_t>();
      d.pos = start;
      const std::string where =
          fmt::format("{}: byte offset {} (chunk), byte {} in it (a Message record)", file().path(), j.offset, start);
      if (!m.ok) {
        j.decode_error = where + ": cut short";
        return;
      }
      if (!selected_.count(channel)) continue;
      std::string why;
      if (!decode_cdr_imu(r + m.at, n - m.at, d.m, why)) {
        j.decode_error = where + ": " + why;
        return;
      }
      j.decoded.push_back(d);
    }
    j.bytes = {};  // the samples are all that is needed now
  }

  // The next chunk, its messages decoded on the core that unpacked it; a message outside any chunk
  // is added here (and an empty job given back).
  ChunkJob* next_decoded_job() override {
    const ChunkDecoder decoder = [this](ChunkJob& j) { decode_chunk(j); };
    ChunkJob* job = queue_.next([&](ChunkJob& j) { return produce(j, true); }, &decoder);
    if (job && job->kind == JobKind::record) {
      message(job->bytes.data(), job->bytes.size(), job->offset);
      return &handled_;
    }
    return job;
  }

  void take(const DecodedImu& d, std::uint64_t at) override {
    auto where = [&] { return fmt::format("byte offset {} (chunk), byte {} in it (a Message record)", at, d.pos); };
    take(d.m, d.record_time_ns, where);
  }

  // One record of the current chunk, for its definitions (the first pass of a file without a
  // summary).
  void inner_definitions() {
    const std::size_t start = pending_;
    auto bad = [&](const std::string& what) {
      fail(chunk_offset_,
           fmt::format("in the chunk, at byte {} of its {} uncompressed bytes: {}", start, chunk_.size(), what));
    };
    if (chunk_.size() - pending_ < 9) bad("a record header cut short");
    const std::uint8_t op = chunk_[pending_];
    const std::uint64_t len = load_le<std::uint64_t>(chunk_.data() + pending_ + 1);
    if (len > chunk_.size() - pending_ - 9) bad(fmt::format("a record of {} bytes runs past the chunk", len));
    const std::uint8_t* c = chunk_.data() + pending_ + 9;
    pending_ += 9 + static_cast<std::size_t>(len);
    if (op != kMessage) definition(op, c, static_cast<std::size_t>(len), chunk_offset_);
  }

  // The first pass of a file without a summary: the schemas and channels wherever they are.
  void scan() {
    while (next_scan_job())
      while (pending_ < chunk_.size()) inner_definitions();
    queue_.reset();
    chunk_.clear();
    pending_ = 0;
    ended_ = false;
  }

  void choose() {
    std::vector<TopicChoice> topics;
    std::map<std::string, std::size_t> index;
    for (const auto& [id, ch] : channels_) {
      const auto schema = schemas_.find(ch.schema);
      const std::string type = schema == schemas_.end() ? std::string("(no schema)") : schema->second;
      if (!index.count(ch.topic)) {
        index[ch.topic] = topics.size();
        topics.push_back({ch.topic, type, 0});
      }
      topics[index[ch.topic]].messages += counts_.count(id) ? counts_[id] : 0;
    }
    const std::size_t k = choose_imu_topic(topics, options().topic, "sensor_msgs/msg/Imu", file().path(), options());
    set_topic(topics[k].name, true);
    for (const auto& [id, ch] : channels_)
      if (ch.topic == topics[k].name) {
        if (ch.encoding != "cdr")
          throw Error(fmt::format("{}: topic {}: message encoding '{}', expected cdr", file().path(),
                                  clipped(ch.topic, 200), clipped(ch.encoding)));
        selected_.insert(id);
      }
  }

  // A Message record outside any chunk.
  void message(const std::uint8_t* c, std::size_t n, std::uint64_t at) {
    Cursor r{c, n};
    const auto channel = r.get<std::uint16_t>();
    r.get<std::uint32_t>();
    const std::uint64_t log_time = r.get<std::uint64_t>();
    r.get<std::uint64_t>();
    auto where = [&] { return fmt::format("byte offset {} (a Message record)", at); };
    if (!r.ok) throw Error(fmt::format("{}: {}: cut short", file().path(), where()));
    if (!selected_.count(channel)) return;
    ImuMessage m;
    std::string error;
    if (!decode_cdr_imu(c + r.at, n - r.at, m, error))
      throw Error(fmt::format("{}: {}: {}", file().path(), where(), error));
    take(m, log_time, where);
  }

  // A decoded message into the block: the clock chosen at the first, the checks of every one.
  void take(const ImuMessage& m, std::uint64_t log_time, const std::function<std::string()>& where) {
    clock_.add(sink(), m, static_cast<std::int64_t>(log_time), options(), where);
  }

  void finish() override {
    if (sink().total() == 0) throw Error(fmt::format("{}: the topic has no messages in the file", file().path()));
    notify(options(), fmt::format("{}: read {} Imu messages", file().path(), sink().total()));
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_mcap(const std::string& path, const LogReadOptions& options) {
  return std::make_unique<McapStream>(path, options);
}

}  // namespace gyrocal::internal
