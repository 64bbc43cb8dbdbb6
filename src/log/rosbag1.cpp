// ROS 1 bags, format 2.0 (ROS wiki, "Bags/Format/2.0"): "#ROSBAG V2.0\n", then records of a
// header (length-prefixed name=value fields; op gives the kind) and data. Messages sit in chunks,
// uncompressed or compressed with bz2 or lz4; the index after the chunks repeats the connections.
// sensor_msgs/Imu is read in ROS 1 serialisation (little-endian, packed).
#include <algorithm>
#include <fmt/format.h>
#include <map>
#include <optional>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {

constexpr std::uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpChunk = 0x05, kOpChunkInfo = 0x06,
                       kOpConnection = 0x07;
constexpr std::size_t kMagicBytes = 13;
constexpr std::size_t kMaxHeaderBytes = std::size_t(64) << 20;
// sensor_msgs/Imu's MD5 sum (ros/common_msgs): the definition this reader decodes.
constexpr std::string_view kImuMd5 = "6a62c6daae103f4ff57a132d6f95cec2";

// The fields of a record header, by name.
struct Header {
  std::map<std::string, std::string, std::less<>> fields;
  std::optional<std::string_view> get(std::string_view name) const {
    const auto it = fields.find(name);
    if (it == fields.end()) return std::nullopt;
    return std::string_view(it->second);
  }
};

// The fields the reader reads (of the bag header, connections, chunks, index records): the only
// ones kept, so that a header of millions of other fields costs no memory.
bool kept_field(std::string_view name) {
  static constexpr std::string_view kNames[] = {"op",     "conn",      "time",       "topic",       "type",
                                                "md5sum", "index_pos", "conn_count", "chunk_count", "compression",
                                                "size",   "ver",       "count",      "chunk_pos"};
  for (std::string_view k : kNames)
    if (k == name) return true;
  return false;
}

// Parses header fields from [p, p + n); an empty string when they are well formed, else what is wrong.
std::string parse_header(const std::uint8_t* p, std::size_t n, Header& h) {
  h.fields.clear();
  std::size_t at = 0;
  while (at < n) {
    if (n - at < 4) return "a header field cut short";
    const std::uint32_t len = load_le<std::uint32_t>(p + at);
    at += 4;
    if (len > n - at) return fmt::format("a header field of {} bytes in a header of {}", len, n);
    const std::string_view field(reinterpret_cast<const char*>(p + at), len);
    const std::size_t eq = field.find('=');
    if (eq == std::string_view::npos) return "a header field without '=': expected name=value";
    if (kept_field(field.substr(0, eq)))
      h.fields.emplace(std::string(field.substr(0, eq)), std::string(field.substr(eq + 1)));
    at += len;
  }
  return {};
}

// The three fields a message record is read by (op, conn, time), found without building a map:
// false when the header is malformed.
struct MessageFields {
  std::uint8_t op = 0;
  std::optional<std::uint32_t> conn;
  std::optional<std::uint64_t> time;
};
bool scan_fields(const std::uint8_t* p, std::size_t n, MessageFields& m) {
  std::size_t at = 0;
  while (at < n) {
    if (n - at < 4) return false;
    const std::uint32_t len = load_le<std::uint32_t>(p + at);
    at += 4;
    if (len > n - at) return false;
    const char* f = reinterpret_cast<const char*>(p + at);
    const void* eq = std::memchr(f, '=', len);
    if (!eq) return false;
    const std::string_view name(f, static_cast<std::size_t>(static_cast<const char*>(eq) - f));
    const std::uint8_t* v = p + at + name.size() + 1;
    const std::size_t vn = len - name.size() - 1;
    if (name == "op" && vn == 1) m.op = v[0];
    if (name == "conn" && vn == 4) m.conn = load_le<std::uint32_t>(v);
    if (name == "time" && vn == 8) m.time = load_le<std::uint64_t>(v);
    at += len;
  }
  return true;
}

// One record of an unpacked chunk: the three fields a message is read by, its header and its data.
struct ChunkRecord {
  MessageFields fields;
  const std::uint8_t* header = nullptr;
  std::uint32_t header_bytes = 0;
  const std::uint8_t* data = nullptr;
  std::uint32_t data_bytes = 0;
  std::size_t start = 0;  // its first byte in the chunk
};

// The records of an unpacked chunk, in order: visit(record) for each. A visit that returns an
// error (what is wrong with the record) stops the walk. A record that runs past the end of a chunk
// the file's end cut short (`cut`) ends it quietly (the cut was warned of); in any other chunk its
// length is corrupt. The error that stopped it, as "in the chunk, at byte N of its M uncompressed
// bytes: what", or empty. Both passes walk chunks with it.
template <typename Visit>
std::string for_each_record(const std::vector<std::uint8_t>& c, bool cut, Visit&& visit) {
  ByteCursor r(c.data(), c.size());
  while (r.left() > 0) {
    ChunkRecord k;
    k.start = r.offset();
    auto bad = [&](const std::string& what) {
      return fmt::format("in the chunk, at byte {} of its {} uncompressed bytes: {}", k.start, c.size(), what);
    };
    const auto past_end = [&](const std::string& what) {
      return cut ? std::string() : bad(what + " runs past the end of the chunk: a corrupt record length");
    };
    k.header_bytes = r.u32();
    if (!r.ok()) return past_end("a record's header length");
    k.header = r.here();
    if (r.bytes(k.header_bytes).size() != k.header_bytes) return past_end("a record header");
    if (!scan_fields(k.header, k.header_bytes, k.fields)) {
      Header h;
      const std::string e = parse_header(k.header, k.header_bytes, h);
      return bad("record header: " + (e.empty() ? std::string("malformed") : e));
    }
    k.data_bytes = r.u32();
    if (!r.ok()) return past_end("a record's data length");
    k.data = r.here();
    if (r.bytes(k.data_bytes).size() != k.data_bytes)
      return past_end(fmt::format("a record of {} bytes", k.data_bytes));
    if (k.fields.op == 0) return bad("a record without op");
    if (const std::string e = visit(k); !e.empty()) return bad(e);
  }
  return {};
}

template <typename T>
std::optional<T> field_value(const Header& h, std::string_view name) {
  const auto v = h.get(name);
  if (!v || v->size() != sizeof(T)) return std::nullopt;
  return load_le<T>(reinterpret_cast<const std::uint8_t*>(v->data()));
}

struct Connection {
  std::string topic, type, md5;
};

class RosBag1Stream final : public ChunkFileReader {
 public:
  RosBag1Stream(const std::string& path, const LogReadOptions& read_options)
      : ChunkFileReader(path, read_options, {true, false}, {"bag", "record", "the bag's chunks"}) {
    file().skip(kMagicBytes);
    Header h;
    std::vector<std::uint8_t> data;
    if (!top_record(h, data)) throw_at_offset(path, kMagicBytes, "no bag header record: expected one after the magic");
    if (op_of(h) != kOpBagHeader) fail(kMagicBytes, "the first record is not the bag header (op 0x03)");
    const auto index = field_value<std::uint64_t>(h, "index_pos");
    if (!index) fail(kMagicBytes, "the bag header has no index_pos");
    first_chunk_ = file().offset();
    index_pos_ = *index;
    if (index_pos_ > 0 && index_pos_ < file().size()) {
      indexed_ = true;
      read_index();
    } else {
      notify(options(), fmt::format("{}: warning: the bag has no index (a recording that did not close): its "
                                    "connections are read from its chunks, a first pass over the file",
                                    path));
      index_pos_ = file().size();
      scan_connections();
    }
    choose();
    file().seek(first_chunk_);
  }

 private:
  std::uint64_t first_chunk_ = 0, index_pos_ = 0;
  bool indexed_ = false;  // the bag closed: its index follows the chunks, and nothing is cut short
  std::map<std::uint32_t, Connection> connections_;
  std::map<std::uint32_t, std::size_t> counts_;  // messages per connection, from the chunk infos
  std::set<std::uint32_t> selected_;
  ChunkQueue queue_{path(), options().threads};
  bool stopped_ = false;
  ImuClock clock_{path(), "the bag's record time"};

  static std::uint8_t op_of(const Header& h) {
    const auto op = h.get("op");
    return op && op->size() == 1 ? static_cast<std::uint8_t>((*op)[0]) : 0;
  }

  // One top-level record at the current offset; false at the end of the file, or when the file ends
  // inside it (warned of; a cut-off uncompressed chunk keeps its whole records in `data`).
  bool top_record(Header& h, std::vector<std::uint8_t>& data, bool* cut = nullptr) {
    const std::uint64_t at = file().offset();
    if (cut) *cut = false;
    const std::uint8_t* p = file().need(4);
    if (!p) {
      if (file().available()) warn_cut(at, "a record's header length");
      return false;
    }
    const std::uint32_t hlen = load_le<std::uint32_t>(p);
    if (hlen > kMaxHeaderBytes) fail(at, fmt::format("a record header of {} bytes: expected a few hundred", hlen));
    p = file().need(4 + std::size_t(hlen) + 4);
    if (!p) {
      warn_cut(at, "a record header");
      return false;
    }
    if (const std::string e = parse_header(p + 4, hlen, h); !e.empty()) fail(at, "record header: " + e);
    const std::uint32_t dlen = load_le<std::uint32_t>(p + 4 + hlen);
    file().skip(4 + std::size_t(hlen) + 4);
    if (dlen > kMaxChunkBytes) fail(at, fmt::format("a record of {} bytes of data: more than a chunk may hold", dlen));
    const std::size_t have = std::min<std::size_t>(dlen, file().available());
    // In a bag that closed, every record before the index ends before it: one that does not has a
    // corrupt length, not a recording cut short.
    const std::uint64_t data_at = file().offset();
    if (indexed_ && data_at < index_pos_ && data_at + dlen > index_pos_)
      fail(at, fmt::format("a record of {} bytes of data (op 0x{:02x}) runs past the bag's index at byte offset {}: "
                           "a corrupt record length",
                           dlen, op_of(h), index_pos_));
    if (have < dlen) {
      warn_cut(at, fmt::format("a record of {} bytes (op 0x{:02x})", dlen, op_of(h)));
      if (cut && op_of(h) == kOpChunk) {
        const std::uint8_t* d = file().need(have);
        data.assign(d, d + have);
        file().skip(have);
        *cut = true;
        return true;
      }
      return false;
    }
    const std::uint8_t* d = file().need(dlen);
    data.assign(d, d + dlen);
    file().skip(dlen);
    return true;
  }

  void connection(const Header& h, const std::uint8_t* data, std::size_t n, std::uint64_t at) {
    const auto conn = field_value<std::uint32_t>(h, "conn");
    const auto topic = h.get("topic");
    if (!conn || !topic) fail(at, "a connection record without conn or topic");
    Header d;
    if (const std::string e = parse_header(data, n, d); !e.empty()) fail(at, "connection record's data: " + e);
    Connection c;
    c.topic = std::string(*topic);
    c.type = std::string(d.get("type").value_or(""));
    c.md5 = std::string(d.get("md5sum").value_or(""));
    connections_[*conn] = std::move(c);
  }

  void read_index() {
    file().seek(index_pos_);
    Header h;
    std::vector<std::uint8_t> data;
    while (true) {
      const std::uint64_t at = file().offset();
      if (!top_record(h, data)) break;
      const std::uint8_t op = op_of(h);
      if (op == kOpConnection) {
        connection(h, data.data(), data.size(), at);
      } else if (op == kOpChunkInfo) {
        for (std::size_t k = 0; k + 8 <= data.size(); k += 8)
          counts_[load_le<std::uint32_t>(data.data() + k)] += load_le<std::uint32_t>(data.data() + k + 4);
      }
    }
  }

  // A ROS 1 bag's chunks name none, bz2 or lz4.
  Compression chunk_compression(const Header& h, std::uint64_t at) const {
    const std::string_view name = h.get("compression").value_or("");
    const std::optional<Compression> kind = name.empty() ? std::nullopt : compression_named(name);
    if (!kind || *kind == Compression::zstd)
      fail(at, fmt::format("chunk compression '{}': expected none, bz2 or lz4", clipped(std::string(name))));
    return *kind;
  }

  // The next chunk from the file, as read (unpacked by the queue); connection records on the way
  // are taken in. False at the index or the end of the file.
  bool produce(ChunkJob& job) {
    Header h;
    while (!stopped_ && file().offset() < index_pos_) {
      const std::uint64_t at = file().offset();
      bool cut = false;
      if (!top_record(h, job.bytes, &cut)) break;
      if (op_of(h) == kOpConnection) {
        connection(h, job.bytes.data(), job.bytes.size(), at);
        continue;
      }
      if (op_of(h) != kOpChunk) continue;
      const auto size = field_value<std::uint32_t>(h, "size");
      if (!size) fail(at, "a chunk record without its size field");
      job.compression = chunk_compression(h, at);
      const bool plain = job.compression == Compression::none;
      if (plain && !cut && job.bytes.size() != *size)
        fail(at, fmt::format("an uncompressed chunk of {} bytes that says it holds {}", job.bytes.size(), *size));
      if (cut) {
        stopped_ = true;    // nothing after it
        if (!plain) break;  // a compressed chunk cut short cannot be read
      }
      job.size = plain ? job.bytes.size() : *size;
      job.offset = at;
      job.kind = JobKind::chunk;
      job.cut = cut;
      return true;
    }
    stopped_ = true;
    return false;
  }

  // The next chunk, unpacked and its selected messages decoded on the core that unpacked it.
  ChunkJob* next_decoded_job() override {
    const ChunkDecoder decoder = [this](ChunkJob& j) { decode_chunk(j); };
    return queue_.next([this](ChunkJob& j) { return produce(j); }, &decoder);
  }

  // The selected messages of an unpacked chunk (on a worker: it reads only what choose() fixed).
  // A record that cannot be read ends it with its message.
  void decode_chunk(ChunkJob& j) const {
    j.decoded.reserve(j.bytes.size() / 320 + 1);  // a sensor_msgs/Imu record is over 320 bytes
    const std::string e = for_each_record(j.bytes, j.cut, [&](const ChunkRecord& k) {
      if (k.fields.op != kOpMessage) return std::string();
      if (!k.fields.conn) return std::string("a message record without conn");
      if (!selected_.count(*k.fields.conn)) return std::string();
      DecodedImu m;
      m.pos = k.start;
      const std::optional<std::uint64_t>& time = k.fields.time;
      m.record_time_ns = time ? (*time & 0xffffffffu) * 1000000000u + (*time >> 32) : kNoTime;
      std::string error;
      if (!decode_ros1_imu(k.data, k.data_bytes, m.m, error)) return "an Imu message: " + error;
      j.decoded.push_back(m);
      return std::string();
    });
    if (!e.empty()) {
      j.decode_error = fmt::format("{}: byte offset {}: {}", path(), j.offset, e);
      return;
    }
    j.bytes = {};  // the samples are all that is needed now
  }

  // The first pass of a bag without an index: the connection records of its chunks.
  void scan_connections() {
    while (ChunkJob* job = queue_.next([this](ChunkJob& j) { return produce(j); })) {
      const std::uint64_t at = job->offset;
      const std::string e = for_each_record(job->bytes, job->cut, [&](const ChunkRecord& k) {
        if (k.fields.op != kOpConnection) return std::string();
        Header h;
        if (const std::string why = parse_header(k.header, k.header_bytes, h); !why.empty())
          return "record header: " + why;
        connection(h, k.data, k.data_bytes, at);
        return std::string();
      });
      if (!e.empty()) fail(at, e);
    }
    queue_.reset();
    stopped_ = false;
  }

  void choose() {
    std::vector<TopicChoice> topics;
    std::map<std::string, std::size_t> index;
    for (const auto& [id, c] : connections_) {
      if (!index.count(c.topic)) {
        index[c.topic] = topics.size();
        topics.push_back({c.topic, c.type, 0});
      }
      topics[index[c.topic]].messages += counts_.count(id) ? counts_[id] : 0;
    }
    const std::size_t k = choose_imu_topic(topics, options().topic, "sensor_msgs/Imu", path(), options());
    set_topic(topics[k].name, true);
    for (const auto& [id, c] : connections_)
      if (c.topic == topics[k].name) {
        if (!c.md5.empty() && c.md5 != kImuMd5)
          throw Error(
              fmt::format("{}: topic {}: sensor_msgs/Imu with MD5 sum {}, expected {} (a different "
                          "definition of the message)",
                          path(), clipped(c.topic, 200), clipped(c.md5), kImuMd5));
        selected_.insert(id);
      }
  }

  static constexpr std::uint64_t kNoTime = ~std::uint64_t(0);

  // A decoded message into the block: the clock chosen at the first, the checks of every one.
  void take(const DecodedImu& d, std::uint64_t at) override {
    auto where = [&] { return fmt::format("byte offset {} (chunk), byte {} in it (an Imu message)", at, d.pos); };
    clock_.add(sink(), d.m, d.record_time_ns == kNoTime ? -1 : static_cast<std::int64_t>(d.record_time_ns), options(),
               where);
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_rosbag1(const std::string& path, const LogReadOptions& options) {
  return std::make_unique<RosBag1Stream>(path, options);
}

}  // namespace gyrocal::internal
