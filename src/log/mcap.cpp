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

// The records of an unpacked chunk, in order: visit(op, content, length, start) for each, where
// start is the record's byte in the chunk. A visit that returns an error (what is wrong with the
// record) stops the walk. The error that stopped it, as "in the chunk, at byte N of its M
// uncompressed bytes: what", or empty at the chunk's end. Both passes walk chunks with it.
template <typename Visit>
std::string for_each_record(const std::vector<std::uint8_t>& c, Visit&& visit) {
  ByteCursor r(c.data(), c.size());
  while (r.left() > 0) {
    const std::size_t start = r.offset();
    auto bad = [&](const std::string& what) {
      return fmt::format("in the chunk, at byte {} of its {} uncompressed bytes: {}", start, c.size(), what);
    };
    const std::uint8_t op = r.u8();
    const std::uint64_t len = r.u64();
    if (!r.ok()) return bad("a record header cut short");
    if (len > r.left()) return bad(fmt::format("a record of {} bytes runs past the chunk", len));
    const std::uint8_t* content = r.here();
    const std::size_t n = static_cast<std::size_t>(len);
    r.bytes(n);
    if (const std::string e = visit(op, content, n, start); !e.empty()) return bad(e);
  }
  return {};
}

// A Message record's head (channel_id, sequence, log_time, publish_time), the cursor left at its
// data; the cursor's ok() says whether the head was whole.
struct MessageHead {
  std::uint16_t channel = 0;
  std::uint64_t log_time = 0;
};
MessageHead message_head(ByteCursor& r) {
  MessageHead h;
  h.channel = r.u16();
  r.u32();
  h.log_time = r.u64();
  r.u64();
  return h;
}

struct Channel {
  std::uint16_t schema = 0;
  std::string topic, encoding;
};

class McapStream final : public ChunkFileReader {
 public:
  McapStream(const std::string& path, const LogReadOptions& read_options)
      : ChunkFileReader(path, read_options, {true, false}, {"file", "record", "the file"}) {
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
  ChunkQueue queue_{path(), options().threads};
  ImuClock clock_{path(), "log_time"};
  ChunkJob handled_;  // the empty job after a message outside any chunk
  bool ended_ = false;
  std::uint64_t data_end_ = 0;  // of a whole file: where its records end (the summary or footer); else 0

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
    ByteCursor r(c, n);
    if (op == kSchema) {
      const auto id = r.get<std::uint16_t>();
      const std::string name(r.string());
      if (!r.ok()) fail(at, "a Schema record cut short: expected id, name, encoding, data");
      schemas_[id] = name;
    } else if (op == kChannel) {
      Channel ch;
      const auto id = r.get<std::uint16_t>();
      ch.schema = r.get<std::uint16_t>();
      ch.topic = std::string(r.string());
      ch.encoding = std::string(r.string());
      if (!r.ok()) fail(at, "a Channel record cut short: expected id, schema_id, topic, message_encoding");
      channels_[id] = std::move(ch);
    }
  }

  void statistics(const std::uint8_t* c, std::size_t n, std::uint64_t at) {
    ByteCursor r(c, n);
    r.get<std::uint64_t>();  // message_count
    r.get<std::uint16_t>();
    for (int i = 0; i < 4; ++i) r.get<std::uint32_t>();
    r.get<std::uint64_t>();
    r.get<std::uint64_t>();
    const std::uint32_t bytes = r.get<std::uint32_t>();
    ByteCursor m(r.here(), std::min<std::size_t>(bytes, r.left()));
    while (m.left() >= 10) {
      const auto id = m.u16();
      counts_[id] = static_cast<std::size_t>(m.u64());
    }
    if (!r.ok()) fail(at, "a Statistics record cut short");
  }

  // MCAP's chunks name lz4, zstd or "" (none).
  Compression chunk_compression(std::string_view name, std::uint64_t at) const {
    const std::optional<Compression> kind = name == "none" ? std::nullopt : compression_named(name);
    if (!kind || *kind == Compression::bz2)
      fail(at, fmt::format("chunk compression '{}': expected none, lz4 or zstd", clipped(std::string(name))));
    return *kind;
  }

  // The next chunk, or (decode) message outside a chunk, from the file; definitions on the way
  // (when not decoding) are taken in. False at DataEnd or the end of the file.
  bool produce(ChunkJob& job, bool decode) {
    while (!ended_) {
      const std::uint64_t at = file().offset();
      const std::uint8_t* h = file().need(9);
      if (!h) {
        if (file().available()) warn_cut(at, "a record header");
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
        warn_cut(at, fmt::format("a record of {} bytes (opcode 0x{:02x})", len, op));
        break;
      }
      const std::uint8_t* c = file().need(9 + len) + 9;
      const std::size_t n = static_cast<std::size_t>(len);
      bool taken = false;
      if (op == kChunk) {
        ByteCursor r(c, n);
        r.get<std::uint64_t>();
        r.get<std::uint64_t>();
        const std::uint64_t size = r.get<std::uint64_t>();
        job.crc = r.get<std::uint32_t>();
        const std::string_view compression = r.string();
        const std::uint64_t records = r.get<std::uint64_t>();
        if (!r.ok() || records > r.left()) fail(at, "a Chunk record cut short: expected its header and records");
        if (size > kMaxChunkBytes)
          fail(at, fmt::format("a chunk of {} bytes uncompressed: more than may be read", size));
        job.compression = chunk_compression(compression, at);
        if (job.compression == Compression::none && size != records)
          fail(at, fmt::format("an uncompressed chunk of {} bytes that says it holds {}", records, size));
        job.bytes.assign(r.here(), r.here() + records);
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
        ByteCursor r(c, n);
        const std::string profile(r.string()), library(r.string());
        if (r.ok() && profile != "ros2")
          notify(options(), fmt::format("{}: MCAP profile '{}' (written by {}): read as ros2, CDR messages", path(),
                                        clipped(profile), clipped(library)));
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

  // The selected messages of an unpacked chunk, decoded (on a worker: it reads only what choose()
  // fixed). The first record that cannot be read ends it with its message.
  void decode_chunk(ChunkJob& j) const {
    j.decoded.reserve(j.bytes.size() / 320 + 1);  // a sensor_msgs/Imu record is over 320 bytes
    const std::string e =
        for_each_record(j.bytes, [&](std::uint8_t op, const std::uint8_t* r, std::size_t n, std::size_t start) {
          if (op != kMessage) return std::string();
          ByteCursor m(r, n);
          const MessageHead head = message_head(m);
          if (!m.ok()) return std::string("a Message record cut short");
          if (!selected_.count(head.channel)) return std::string();
          DecodedImu d;
          d.record_time_ns = head.log_time;
          d.pos = start;
          std::string why;
          if (!decode_cdr_imu(m.here(), m.left(), d.m, why)) return "a Message record: " + why;
          j.decoded.push_back(d);
          return std::string();
        });
    if (!e.empty()) {
      j.decode_error = fmt::format("{}: byte offset {}: {}", path(), j.offset, e);
      return;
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

  // The first pass of a file without a summary: the schemas and channels wherever they are.
  void scan() {
    while (ChunkJob* job = queue_.next([&](ChunkJob& j) { return produce(j, false); })) {
      const std::uint64_t at = job->offset;
      const std::string e =
          for_each_record(job->bytes, [&](std::uint8_t op, const std::uint8_t* c, std::size_t n, std::size_t) {
            if (op != kMessage) definition(op, c, n, at);
            return std::string();
          });
      if (!e.empty()) fail(at, e);
    }
    queue_.reset();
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
    const std::size_t k = choose_imu_topic(topics, options().topic, "sensor_msgs/msg/Imu", path(), options());
    set_topic(topics[k].name, true);
    for (const auto& [id, ch] : channels_)
      if (ch.topic == topics[k].name) {
        if (ch.encoding != "cdr")
          throw Error(fmt::format("{}: topic {}: message encoding '{}', expected cdr", path(), clipped(ch.topic, 200),
                                  clipped(ch.encoding)));
        selected_.insert(id);
      }
  }

  // A Message record outside any chunk.
  void message(const std::uint8_t* c, std::size_t n, std::uint64_t at) {
    ByteCursor r(c, n);
    const MessageHead head = message_head(r);
    auto where = [&] { return fmt::format("byte offset {} (a Message record)", at); };
    if (!r.ok()) throw Error(fmt::format("{}: {}: cut short", path(), where()));
    if (!selected_.count(head.channel)) return;
    ImuMessage m;
    std::string error;
    if (!decode_cdr_imu(r.here(), r.left(), m, error)) throw Error(fmt::format("{}: {}: {}", path(), where(), error));
    take(m, head.log_time, where);
  }

  // A decoded message into the block: the clock chosen at the first, the checks of every one.
  void take(const ImuMessage& m, std::uint64_t log_time, const std::function<std::string()>& where) {
    clock_.add(sink(), m, static_cast<std::int64_t>(log_time), options(), where);
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_mcap(const std::string& path, const LogReadOptions& options) {
  return std::make_unique<McapStream>(path, options);
}

}  // namespace gyrocal::internal
