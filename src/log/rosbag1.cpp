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
      : ChunkFileReader(path, read_options, {true, false}) {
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
  ChunkQueue queue_{file().path(), options().threads};
  std::vector<std::uint8_t> chunk_;  // the records of the chunk being read
  std::uint64_t chunk_offset_ = 0;
  bool chunk_cut_ = false;
  bool stopped_ = false;
  ImuClock clock_{file().path(), "the bag's record time"};

  [[noreturn]] void fail(std::uint64_t at, const std::string& what) const { throw_at_offset(file().path(), at, what); }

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
      if (file().available()) truncated(at, "a record's header length");
      return false;
    }
    const std::uint32_t hlen = load_le<std::uint32_t>(p);
    if (hlen > kMaxHeaderBytes) fail(at, fmt::format("a record header of {} bytes: expected a few hundred", hlen));
    p = file().need(4 + std::size_t(hlen) + 4);
    if (!p) {
      truncated(at, "a record header");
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
      truncated(at, fmt::format("a record of {} bytes (op 0x{:02x})", dlen, op_of(h)));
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

  void truncated(std::uint64_t at, const std::string& what) {
    notify(options(), fmt::format("{}: warning: the bag ends at byte offset {} inside {} that starts at byte offset {} "
                                  "(a recording cut short): read up to the last whole record",
                                  file().path(), file().size(), what, at));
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
      job.compression = std::string(h.get("compression").value_or(""));
      const auto size = field_value<std::uint32_t>(h, "size");
      if (!size) fail(at, "a chunk record without its size field");
      if (job.compression != "none" && job.compression != "bz2" && job.compression != "lz4")
        fail(at, fmt::format("chunk compression '{}': expected none, bz2 or lz4", clipped(job.compression)));
      if (job.compression == "none" && !cut && job.bytes.size() != *size)
        fail(at, fmt::format("an uncompressed chunk of {} bytes that says it holds {}", job.bytes.size(), *size));
      if (cut) {
        stopped_ = true;                       // nothing after it
        if (job.compression != "none") break;  // a compressed chunk cut short cannot be read
      }
      job.size = job.compression == "none" ? job.bytes.size() : *size;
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
  // A record that cannot be read ends it with its message; a record cut off by the end of the file
  // ends it quietly.
  void decode_chunk(ChunkJob& j) const {
    const std::vector<std::uint8_t>& c = j.bytes;
    std::size_t pos = 0;
    j.decoded.reserve(c.size() / 320 + 1);  // a sensor_msgs/Imu record is over 320 bytes
    while (pos < c.size()) {
      const std::size_t start = pos;
      auto bad = [&](const std::string& what) {
        j.decode_error = fmt::format("{}: byte offset {}: in the chunk, at byte {} of its {} uncompressed bytes: {}",
                                     file().path(), j.offset, start, c.size(), what);
      };
      // A record that runs past the chunk ends a chunk the file's end cut short, quietly (the
      // cut was warned of); in any other chunk its length is corrupt.
      const auto past_end = [&](const char* what) {
        if (!j.cut) bad(fmt::format("{} runs past the end of the chunk: a corrupt record length", what));
      };
      if (c.size() - pos < 4) return past_end("a record's header length");
      const std::uint32_t hlen = load_le<std::uint32_t>(c.data() + pos);
      if (hlen > c.size() - pos - 4) return past_end("a record header");
      const std::uint8_t* header = c.data() + pos + 4;
      MessageFields fields;
      if (!scan_fields(header, hlen, fields)) {
        Header h;
        const std::string e = parse_header(header, hlen, h);
        return bad("record header: " + (e.empty() ? std::string("malformed") : e));
      }
      pos += 4 + std::size_t(hlen);
      if (c.size() - pos < 4) return past_end("a record's data length");
      const std::uint32_t dlen = load_le<std::uint32_t>(c.data() + pos);
      pos += 4;
      if (dlen > c.size() - pos) return past_end(fmt::format("a record of {} bytes", dlen).c_str());
      const std::uint8_t* d = c.data() + pos;
      pos += dlen;
      if (fields.op == 0) return bad("a record without op");
      if (fields.op != kOpMessage) continue;
      if (!fields.conn) return bad("a message record without conn");
      if (!selected_.count(*fields.conn)) continue;
      DecodedImu m;
      m.pos = start;
      m.record_time_ns = fields.time ? (*fields.time & 0xffffffffu) * 1000000000u + (*fields.time >> 32) : kNoTime;
      std::string error;
      if (!decode_ros1_imu(d, dlen, m.m, error)) {
        j.decode_error = fmt::format("{}: byte offset {} (chunk), byte {} in it (an Imu message): {}", file().path(),
                                     j.offset, start, error);
        return;
      }
      j.decoded.push_back(m);
    }
    j.bytes = {};  // the samples are all that is needed now
  }

  bool next_chunk() {
    ChunkJob* job = queue_.next([this](ChunkJob& j) { return produce(j); });
    if (!job) return false;
    chunk_.swap(job->bytes);
    chunk_offset_ = job->offset;
    chunk_cut_ = job->cut;
    return true;
  }

  // The connection records of a chunk (the first pass of a bag without an index). Only a chunk the
  // end of the file cut short may end inside a record.
  void inner_records(const std::vector<std::uint8_t>& c, std::uint64_t at, bool cut) {
    Header h;
    std::size_t pos = 0;
    while (pos < c.size()) {
      const std::size_t start = pos;
      auto bad = [&](const std::string& what) {
        fail(at, fmt::format("in the chunk, at byte {} of its {} uncompressed bytes: {}", start, c.size(), what));
      };
      const auto past_end = [&](const char* what) {
        if (!cut) bad(std::string(what) + " runs past the end of the chunk: a corrupt record length");
      };
      if (c.size() - pos < 4) return past_end("a record's header length");
      const std::uint32_t hlen = load_le<std::uint32_t>(c.data() + pos);
      if (hlen > c.size() - pos - 4) return past_end("a record header");
      const std::uint8_t* header = c.data() + pos + 4;
      MessageFields fields;
      if (!scan_fields(header, hlen, fields)) {
        const std::string e = parse_header(header, hlen, h);
        bad("record header: " + (e.empty() ? std::string("malformed") : e));
      }
      pos += 4 + std::size_t(hlen);
      if (c.size() - pos < 4) return past_end("a record's data length");
      const std::uint32_t dlen = load_le<std::uint32_t>(c.data() + pos);
      pos += 4;
      if (dlen > c.size() - pos) return past_end("a record's data");
      const std::uint8_t* d = c.data() + pos;
      pos += dlen;
      const std::uint8_t op = fields.op;
      if (op == kOpConnection) {
        if (const std::string e = parse_header(header, hlen, h); !e.empty()) bad("record header: " + e);
        connection(h, d, dlen, at);
      } else if (op == 0) {
        bad("a record without op");
      }
    }
  }

  void scan_connections() {
    while (next_chunk()) inner_records(chunk_, chunk_offset_, chunk_cut_);
    queue_.reset();
    chunk_.clear();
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
    const std::size_t k = choose_imu_topic(topics, options().topic, "sensor_msgs/Imu", file().path(), options());
    set_topic(topics[k].name, true);
    for (const auto& [id, c] : connections_)
      if (c.topic == topics[k].name) {
        if (!c.md5.empty() && c.md5 != kImuMd5)
          throw Error(
              fmt::format("{}: topic {}: sensor_msgs/Imu with MD5 sum {}, expected {} (a different "
                          "definition of the message)",
                          file().path(), clipped(c.topic, 200), clipped(c.md5), kImuMd5));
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

  void finish() override {
    if (sink().total() == 0)
      throw Error(fmt::format("{}: the topic has no messages in the bag's chunks", file().path()));
    notify(options(), fmt::format("{}: read {} Imu messages", file().path(), sink().total()));
  }
};

}  // namespace

std::unique_ptr<ImuStream> open_rosbag1(const std::string& path, const LogReadOptions& options) {
  return std::make_unique<RosBag1Stream>(path, options);
}

}  // namespace gyrocal::internal
