// The binary readers' shared parts: format detection, the bounded file buffer, the sample sink,
// the decompressors (Debian's libbz2, liblz4, libzstd), CRC-32, and sensor_msgs/Imu decoding.
#include <algorithm>
#include <array>
#include <bzlib.h>
#if defined(__x86_64__)
#include <immintrin.h>
#endif
#include <cerrno>
#include <cmath>
#include <dirent.h>
#include <exception>
#include <fmt/format.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/signals.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/log/timing.hpp"

#include "binary_internal.hpp"

namespace gyrocal {

namespace {

bool starts_with(const std::string& head, std::string_view magic) {
  return head.size() >= magic.size() && std::memcmp(head.data(), magic.data(), magic.size()) == 0;
}

}  // namespace

LogFormat detect_log_format(InputFile& in) {
  const std::string head = in.head(16);
  if (starts_with(head, std::string_view("ULog\x01\x12\x35", 7))) return LogFormat::ulog;
  if (starts_with(head, std::string_view("\xa3\x95\x80", 3))) return LogFormat::dataflash;
  if (starts_with(head, "#ROSBAG V2.0\n")) return LogFormat::rosbag1;
  if (starts_with(head, std::string_view("SQLite format 3\0", 16))) return LogFormat::rosbag2_sqlite3;
  if (starts_with(head, std::string_view("\x89MCAP0\r\n", 8))) return LogFormat::mcap;
  return LogFormat::csv;
}

LogFormat detect_log_format(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return LogFormat::rosbag2_folder;
  InputFile in(path);
  return detect_log_format(in);
}

namespace {

constexpr EnumTable<LogFormat, 7> kLogFormats{"log format",
                                              {{{LogFormat::csv, "CSV"},
                                                {LogFormat::ulog, "PX4 ULog"},
                                                {LogFormat::dataflash, "ArduPilot DataFlash"},
                                                {LogFormat::rosbag1, "ROS 1 bag"},
                                                {LogFormat::rosbag2_sqlite3, "rosbag2 sqlite3"},
                                                {LogFormat::mcap, "MCAP"},
                                                {LogFormat::rosbag2_folder, "rosbag2 folder"}}}};

}  // namespace

const char* log_format_name(LogFormat format) { return kLogFormats.name(format).data(); }

namespace internal {

void notify(const LogReadOptions& options, const std::string& message) {
  if (options.notice) options.notice(message);
}

void throw_at_offset(const std::string& path, std::uint64_t offset, const std::string& message) {
  throw Error(fmt::format("{}: byte offset {}: {}", path, offset, message));
}

std::unique_ptr<ImuStream> open_imu_stream(const std::string& path, LogFormat format, const LogReadOptions& options) {
  if (format != LogFormat::csv && (options.gyro_lsb_per_dps != 0 || options.accel_lsb_per_g != 0))
    throw_usage(std::string("--lsb-per-dps and --accel-lsb-per-g are for CSV logs in counts: a ") +
                log_format_name(format) + " log is read in its own units");
  switch (format) {
    case LogFormat::ulog:
      return open_ulog(path, options);
    case LogFormat::dataflash:
      return open_dataflash(path, options);
    case LogFormat::rosbag1:
      return open_rosbag1(path, options);
    case LogFormat::rosbag2_sqlite3:
    case LogFormat::rosbag2_folder:
      return open_rosbag2(path, options);
    case LogFormat::mcap:
      return open_mcap(path, options);
    case LogFormat::csv:
      break;
  }
  return nullptr;
}

// ByteFile ------------------------------------------------------------------------------------

namespace {
constexpr std::uint64_t kKeptBehind = std::uint64_t(8) << 20;
}

ByteFile::ByteFile(const std::string& path) : path_(path), in_(path) {
  in_.complete();
  size_ = in_.size();
  if (size_ > 0) {
    void* m = ::mmap(nullptr, static_cast<std::size_t>(size_), PROT_READ, MAP_PRIVATE, in_.fd(), 0);
    if (m != MAP_FAILED) {
      map_ = static_cast<const std::uint8_t*>(m);
      map_slot_ = register_mapping(m, static_cast<std::size_t>(size_), path);
      ::madvise(m, static_cast<std::size_t>(size_), MADV_SEQUENTIAL);
      return;
    }
  }
  buffer_.resize(1 << 20);
}

ByteFile::~ByteFile() {
  unregister_mapping(map_slot_);
  if (map_) ::munmap(const_cast<std::uint8_t*>(map_), static_cast<std::size_t>(size_));
}

void ByteFile::release_behind() {
  if (offset_ < released_ + 2 * kKeptBehind) return;
  const std::uint64_t page = static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
  const std::uint64_t to = (offset_ - kKeptBehind) / page * page;
  if (to <= released_) return;
  ::madvise(const_cast<std::uint8_t*>(map_) + released_, static_cast<std::size_t>(to - released_), MADV_DONTNEED);
  released_ = to;
}

const std::uint8_t* ByteFile::need(std::size_t n) {
  if (map_) return n <= size_ - std::min(size_, offset_) ? map_ + offset_ : nullptr;
  if (end_ - pos_ >= n) return buffer_.data() + pos_;
  if (n > size_ - std::min(size_, offset_)) return nullptr;  // the file ends first: no read, no allocation
  std::memmove(buffer_.data(), buffer_.data() + pos_, end_ - pos_);
  end_ -= pos_;
  pos_ = 0;
  if (buffer_.size() < n) buffer_.resize(std::max(n, buffer_.size() * 2));
  while (end_ < n) {
    const std::size_t want = std::max(n - end_, std::min<std::size_t>(buffer_.size() - end_, 1 << 20));
    const std::size_t got = in_.read_at(reinterpret_cast<char*>(buffer_.data()) + end_,
                                        std::min(want, buffer_.size() - end_), offset_ + end_);
    end_ += got;
    if (got == 0) return nullptr;
  }
  return buffer_.data() + pos_;
}

std::size_t ByteFile::available() { return static_cast<std::size_t>(size_ - std::min(size_, offset_)); }

void ByteFile::skip(std::size_t n) {
  if (map_) {
    offset_ += n;
    release_behind();
    return;
  }
  if (end_ - pos_ >= n) {
    pos_ += n;
  } else {  // past the buffer: seek
    seek(offset_ + n);
    return;
  }
  offset_ += n;
}

void ByteFile::seek(std::uint64_t offset) {
  if (map_) {
    offset_ = offset;
    // Back before what was given back: those pages come again from the page cache on use.
    if (offset_ < released_)
      released_ = offset_ / static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE)) *
                  static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
    release_behind();
    return;
  }
  if (offset >= offset_ && offset - offset_ <= end_ - pos_) {
    pos_ += static_cast<std::size_t>(offset - offset_);
    offset_ = offset;
    return;
  }
  offset_ = offset;
  pos_ = end_ = 0;
}

// Columns and samples --------------------------------------------------------------------------

std::vector<std::string> StreamColumns::names() const {
  std::vector<std::string> n = {"t", "gx", "gy", "gz"};
  if (accel) n.insert(n.end(), {"ax", "ay", "az"});
  if (temp) n.emplace_back("temp");
  return n;
}

void SampleSink::begin(RateLog& block, const std::vector<std::string>& names, bool append) {
  block_ = &block;
  if (append && block.names == names && block.columns.size() == names.size()) {
    first_row_ = block.rows();
    return;
  }
  block.source = path_;
  block.names = names;
  block.columns.resize(names.size());
  for (auto& c : block.columns) {
    c.clear();
    c.reserve(kBlockRows);
  }
  block.line_marks.clear();
  first_row_ = 0;
}

void SampleSink::add(double t_s,
                     const double gyro_rad_s[3],
                     const double* accel_m_s2,
                     double temp_c,
                     const std::function<std::string()>& where) {
  auto refuse = [&](const std::string& what) { throw Error(fmt::format("{}: {}: {}", path_, where(), what)); };
  if (!std::isfinite(t_s)) refuse("the time is not a finite number");
  if (!(t_s > last_t_)) refuse(time_goes_back(t_s, last_t_, "the sensor's time"));
  constexpr double kDegPerRad = 180.0 / kPi;
  auto& c = block_->columns;
  c[0].push_back(t_s);
  for (int i = 0; i < 3; ++i) {
    const double dps = gyro_rad_s[i] * kDegPerRad;  // finite rad/s can overflow as deg/s
    if (!std::isfinite(dps))
      refuse(fmt::format("g{}: expected a finite rate, found {} rad/s", axis_letter(i), gyro_rad_s[i]));
    c[static_cast<std::size_t>(1 + i)].push_back(dps);
  }
  std::size_t k = 4;
  if (columns_.accel) {
    for (int i = 0; i < 3; ++i) {
      const double a = accel_m_s2 ? accel_m_s2[i] : NAN;
      if (!std::isfinite(a)) refuse(fmt::format("a{}: expected a finite specific force, found {}", axis_letter(i), a));
      c[k++].push_back(a);
    }
  }
  if (columns_.temp) {
    if (!std::isfinite(temp_c)) refuse(fmt::format("temp: expected a finite temperature, found {}", temp_c));
    c[k++].push_back(temp_c);
  }
  last_t_ = t_s;
  ++total_;
}

// Decompression --------------------------------------------------------------------------------

namespace {
void check_size(std::size_t size, const std::string& path, std::uint64_t offset) {
  if (size > kMaxChunkBytes)
    throw_at_offset(path, offset,
                    fmt::format("a compressed chunk claims {} bytes uncompressed, more than the {} MiB a chunk may "
                                "hold: a corrupt chunk",
                                size, kMaxChunkBytes >> 20));
}
}  // namespace

namespace {

// The output buffer of a decompression: it grows with what comes out, up to the size the chunk
// claims, so that a chunk which claims much and holds little costs little. Once full, the
// decompressor writes to a one-byte spare, so that it can finish its stream (a checksum, an end
// mark) and any byte more is seen.
struct Output {
  std::vector<std::uint8_t>& out;
  std::size_t size, produced = 0;
  bool full = false, overflow = false;
  std::uint8_t spare = 0;
  Output(std::vector<std::uint8_t>& o, std::size_t claimed, std::size_t input) : out(o), size(claimed) {
    out.resize(std::min(claimed, std::max<std::size_t>(input * 64, std::size_t(1) << 20)));
  }
  void make_room() {
    if (produced < out.size()) return;
    if (out.size() < size)
      out.resize(std::min(size, std::max<std::size_t>(out.size() * 2, 1)));
    else
      full = true;
  }
  std::uint8_t* next() { return full ? &spare : out.data() + produced; }
  std::size_t room() const { return full ? 1 : out.size() - produced; }
  void advance(std::size_t k) {
    if (full)
      overflow = overflow || k > 0;
    else
      produced += k;
  }
};

[[noreturn]] void corrupt(const char* kind,
                          const std::string& what,
                          std::size_t produced,
                          std::size_t size,
                          const std::string& path,
                          std::uint64_t offset) {
  throw_at_offset(path, offset,
                  fmt::format("corrupt {} chunk ({}{} bytes out, of the {} it should hold): expected a whole {} stream",
                              kind, what.empty() ? "" : what + ", ", produced, size, kind));
}

}  // namespace

void decompress_bz2(const std::uint8_t* in,
                    std::size_t n,
                    std::vector<std::uint8_t>& out,
                    std::size_t size,
                    const std::string& path,
                    std::uint64_t offset) {
  check_size(size, path, offset);
  if (n > 0xffffffffu) throw_at_offset(path, offset, "a bz2 chunk over 4 GiB: expected a chunk of a few MiB");
  Output o(out, size, n);
  bz_stream z{};
  if (BZ2_bzDecompressInit(&z, 0, 0) != BZ_OK) throw_at_offset(path, offset, "cannot start a bz2 decompressor");
  z.next_in = const_cast<char*>(reinterpret_cast<const char*>(in));
  z.avail_in = static_cast<unsigned int>(n);
  int rc = BZ_OK;
  std::string error;
  while (true) {
    o.make_room();
    z.next_out = reinterpret_cast<char*>(o.next());
    z.avail_out = static_cast<unsigned int>(std::min<std::size_t>(o.room(), 0xffffffffu));
    const unsigned int before = z.avail_out;
    const unsigned int input_before = z.avail_in;
    rc = BZ2_bzDecompress(&z);
    o.advance(before - z.avail_out);
    if (o.overflow) {
      error = "more bytes than it claims";
      break;
    }
    if (rc == BZ_STREAM_END) break;
    if (rc != BZ_OK) {
      error = fmt::format("libbz2 error {}", rc);
      break;
    }
    if (before == z.avail_out && input_before == z.avail_in) {
      error = "the stream ends early";
      break;
    }
  }
  BZ2_bzDecompressEnd(&z);
  if (rc != BZ_STREAM_END || !error.empty() || o.produced != size)
    corrupt("bz2", error, o.produced, size, path, offset);
}

void decompress_lz4_frame(const std::uint8_t* in,
                          std::size_t n,
                          std::vector<std::uint8_t>& out,
                          std::size_t size,
                          const std::string& path,
                          std::uint64_t offset) {
  check_size(size, path, offset);
  Output o(out, size, n);
  LZ4F_dctx* ctx = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)))
    throw_at_offset(path, offset, "cannot start an lz4 decompressor");
  std::size_t consumed = 0, rc = 1;
  std::string error;
  while (rc != 0) {
    o.make_room();
    std::size_t dst = o.room(), src = n - consumed;
    rc = LZ4F_decompress(ctx, o.next(), &dst, in + consumed, &src, nullptr);
    if (LZ4F_isError(rc)) {
      error = LZ4F_getErrorName(rc);
      break;
    }
    o.advance(dst);
    consumed += src;
    if (o.overflow) {
      error = "more bytes than it claims";
      break;
    }
    if (rc != 0 && dst == 0 && src == 0) {
      error = "the frame ends early";
      break;
    }
  }
  LZ4F_freeDecompressionContext(ctx);
  if (!error.empty() || o.produced != size) corrupt("lz4", error, o.produced, size, path, offset);
}

void decompress_zstd(const std::uint8_t* in,
                     std::size_t n,
                     std::vector<std::uint8_t>& out,
                     std::size_t size,
                     const std::string& path,
                     std::uint64_t offset) {
  check_size(size, path, offset);
  // A frame that states its size must state the chunk's: checked before anything is allocated.
  const unsigned long long stated = ZSTD_getFrameContentSize(in, n);
  if (stated != ZSTD_CONTENTSIZE_UNKNOWN && stated != ZSTD_CONTENTSIZE_ERROR && stated != size)
    corrupt("zstd", fmt::format("its frame says {} bytes", stated), 0, size, path, offset);
  Output o(out, size, n);
  // One decompression context per thread, reset for each chunk.
  struct Context {
    ZSTD_DCtx* ctx = ZSTD_createDCtx();
    ~Context() { ZSTD_freeDCtx(ctx); }
  };
  static thread_local Context context;
  ZSTD_DCtx* ctx = context.ctx;
  if (!ctx) throw_at_offset(path, offset, "cannot start a zstd decompressor");
  ZSTD_DCtx_reset(ctx, ZSTD_reset_session_only);
  ZSTD_inBuffer src{in, n, 0};
  std::string error;
  std::size_t rc = 1;
  while (rc != 0) {
    o.make_room();
    ZSTD_outBuffer dst{o.next(), o.room(), 0};
    const std::size_t input_before = src.pos;
    rc = ZSTD_decompressStream(ctx, &dst, &src);
    if (ZSTD_isError(rc)) {
      error = ZSTD_getErrorName(rc);
      break;
    }
    o.advance(dst.pos);
    if (o.overflow) {
      error = "more bytes than it claims";
      break;
    }
    if (rc != 0 && dst.pos == 0 && src.pos == input_before) {
      error = "the frame ends early";
      break;
    }
  }
  if (!error.empty() || o.produced != size) corrupt("zstd", error, o.produced, size, path, offset);
}

void unpack_chunks(std::vector<ChunkJob>& jobs, const std::string& path, const ChunkDecoder* decode, unsigned threads) {
  std::vector<std::exception_ptr> errors(jobs.size());
  parallel_for(jobs.size(), threads, [&](std::size_t i) {
    ChunkJob& job = jobs[i];
    if (job.kind != JobKind::chunk) return;
    try {
      std::vector<std::uint8_t> out;
      if (job.compression == "bz2")
        decompress_bz2(job.bytes.data(), job.bytes.size(), out, job.size, path, job.offset);
      else if (job.compression == "lz4")
        decompress_lz4_frame(job.bytes.data(), job.bytes.size(), out, job.size, path, job.offset);
      else if (job.compression == "zstd")
        decompress_zstd(job.bytes.data(), job.bytes.size(), out, job.size, path, job.offset);
      else
        out.swap(job.bytes);
      if (job.crc != 0) {
        const std::uint32_t crc = crc32(out.data(), out.size());
        if (crc != job.crc)
          throw_at_offset(
              path, job.offset,
              fmt::format("a corrupt chunk: its records' CRC-32 is {:08x}, the chunk says {:08x}", crc, job.crc));
      }
      job.bytes.swap(out);
      if (decode) (*decode)(job);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

ChunkJob* ChunkQueue::next(const Produce& produce, const ChunkDecoder* decode) {
  if (pos_ < jobs_.size()) return &jobs_[pos_++];
  jobs_.clear();
  pos_ = 0;
  if (ended_) return nullptr;
  const std::size_t most = 2 * std::size_t(thread_count(threads_));
  std::size_t bytes = 0;
  while (jobs_.size() < most && bytes < (std::size_t(64) << 20)) {
    ChunkJob job;
    if (!produce(job)) {
      ended_ = true;
      break;
    }
    bytes += job.kind == JobKind::chunk ? job.size : job.bytes.size();
    jobs_.push_back(std::move(job));
  }
  unpack_chunks(jobs_, path_, decode, threads_);
  if (jobs_.empty()) return nullptr;
  return &jobs_[pos_++];
}

namespace {

// The CRC register after n bytes (reflected, no inversion), by slicing by 8: eight tables, eight
// bytes a step.
std::uint32_t crc_register(std::uint32_t reg, const std::uint8_t* p, std::size_t n) {
  static const auto tables = [] {
    std::array<std::array<std::uint32_t, 256>, 8> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (std::size_t k = 1; k < 8; ++k)
      for (std::size_t i = 0; i < 256; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xffu];
    return t;
  }();
  while (n >= 8) {
    const std::uint32_t lo = load_le<std::uint32_t>(p) ^ reg, hi = load_le<std::uint32_t>(p + 4);
    reg = tables[7][lo & 0xffu] ^ tables[6][(lo >> 8) & 0xffu] ^ tables[5][(lo >> 16) & 0xffu] ^ tables[4][lo >> 24] ^
          tables[3][hi & 0xffu] ^ tables[2][(hi >> 8) & 0xffu] ^ tables[1][(hi >> 16) & 0xffu] ^ tables[0][hi >> 24];
    p += 8;
    n -= 8;
  }
  while (n--) reg = tables[0][(reg ^ *p++) & 0xffu] ^ (reg >> 8);
  return reg;
}

#if defined(__x86_64__)
// Folding by carry-less multiplication (the method of Gopal et al., "Fast CRC computation for
// generic polynomials using PCLMULQDQ instruction", Intel, 2009), with its constants computed
// here. In a 16-byte block loaded little-endian, register bit m is the coefficient of x^(127-m)
// (the first bit of the stream is the highest power). A block X = H x^64 + L (H in the low
// quadword) moved D bits on is congruent, mod P, to H (x^(64+D) mod P) + L (x^D mod P), products
// of degree at most 94 that are a block again. So blocks fold into later ones until one is left,
// whose CRC register (from 0) with the bytes after it is the register of the whole.
// The reflected product of two reflected quadwords has bit m at x^(126-m), one short of the
// block's x^(127-m): so the constant for x^power is x^(power-1) mod P, reflected.
std::uint64_t fold_constant(unsigned power) {
  std::uint64_t r = 1;  // x^(power-1) mod P, P = x^32 + 0x04C11DB7
  for (unsigned i = 0; i + 1 < power; ++i) {
    r <<= 1;
    if (r & (std::uint64_t(1) << 32)) r ^= 0x104C11DB7ull;
  }
  std::uint64_t reflected = 0;
  for (unsigned d = 0; d < 64; ++d)
    if (r >> d & 1u) reflected |= std::uint64_t(1) << (63 - d);
  return reflected;
}

__attribute__((target("pclmul,sse4.1"))) inline __m128i load(const std::uint8_t* q) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(q));
}
__attribute__((target("pclmul,sse4.1"))) inline __m128i fold(__m128i x, __m128i k) {
  return _mm_xor_si128(_mm_clmulepi64_si128(x, k, 0x00), _mm_clmulepi64_si128(x, k, 0x11));
}

__attribute__((target("pclmul,sse4.1"))) std::uint32_t crc_register_clmul(std::uint32_t reg,
                                                                          const std::uint8_t*& p,
                                                                          std::size_t& n) {
  static const __m128i k512 =
      _mm_set_epi64x(static_cast<long long>(fold_constant(512)), static_cast<long long>(fold_constant(576)));
  static const __m128i k128 =
      _mm_set_epi64x(static_cast<long long>(fold_constant(128)), static_cast<long long>(fold_constant(192)));
  __m128i x0 = _mm_xor_si128(load(p), _mm_cvtsi32_si128(static_cast<int>(reg)));
  __m128i x1 = load(p + 16), x2 = load(p + 32), x3 = load(p + 48);
  p += 64;
  n -= 64;
  while (n >= 64) {
    x0 = _mm_xor_si128(fold(x0, k512), load(p));
    x1 = _mm_xor_si128(fold(x1, k512), load(p + 16));
    x2 = _mm_xor_si128(fold(x2, k512), load(p + 32));
    x3 = _mm_xor_si128(fold(x3, k512), load(p + 48));
    p += 64;
    n -= 64;
  }
  __m128i x = _mm_xor_si128(fold(x0, k128), x1);
  x = _mm_xor_si128(fold(x, k128), x2);
  x = _mm_xor_si128(fold(x, k128), x3);
  while (n >= 16) {
    x = _mm_xor_si128(fold(x, k128), load(p));
    p += 16;
    n -= 16;
  }
  alignas(16) std::uint8_t last[16];
  _mm_store_si128(reinterpret_cast<__m128i*>(last), x);
  return crc_register(0, last, 16);
}

bool has_clmul() {
  static const bool yes = __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("sse4.1");
  return yes;
}
#endif

}  // namespace

std::uint32_t crc32(const std::uint8_t* p, std::size_t n, std::uint32_t crc) {
  std::uint32_t reg = ~crc;
#if defined(__x86_64__)
  if (n >= 64 && has_clmul()) reg = crc_register_clmul(reg, p, n);
#endif
  return ~crc_register(reg, p, n);
}

// The bytewise definition, for tests of the fast forms.
std::uint32_t crc32_bytewise(const std::uint8_t* p, std::size_t n, std::uint32_t crc) {
  crc = ~crc;
  while (n--) {
    crc ^= *p++;
    for (int k = 0; k < 8; ++k) crc = (crc & 1u) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

// sensor_msgs/Imu ------------------------------------------------------------------------------

namespace {

// The 37 float64 after the header: orientation (4), its covariance (9), angular_velocity (3), its
// covariance (9), linear_acceleration (3), its covariance (9).
constexpr std::size_t kImuDoubles = 37;

template <typename Load>
void fill_imu(const std::uint8_t* d, ImuMessage& m, Load load) {
  for (int i = 0; i < 3; ++i) m.gyro_rad_s[i] = load(d + 8 * (13 + i));
  m.gyro_provided = load(d + 8 * 16) != -1.0;
  for (int i = 0; i < 3; ++i) m.accel_m_s2[i] = load(d + 8 * (25 + i));
}

}  // namespace

bool decode_ros1_imu(const std::uint8_t* p, std::size_t n, ImuMessage& m, std::string& error) {
  // Header: uint32 seq, time stamp (uint32 sec, uint32 nsec), string frame_id (uint32 length).
  if (n < 16) {
    error = fmt::format("{} bytes, fewer than a sensor_msgs/Imu header", n);
    return false;
  }
  const std::uint32_t sec = load_le<std::uint32_t>(p + 4), nsec = load_le<std::uint32_t>(p + 8);
  const std::uint32_t len = load_le<std::uint32_t>(p + 12);
  const std::size_t expected = 16 + static_cast<std::size_t>(len) + 8 * kImuDoubles;
  if (len > n || n != expected) {
    error = fmt::format("{} bytes, expected {} for a sensor_msgs/Imu with a frame_id of {} bytes", n,
                        len > n ? std::string("more") : std::to_string(expected), len);
    return false;
  }
  m.stamp_ns = static_cast<std::int64_t>(sec) * 1000000000 + nsec;
  fill_imu(p + 16 + len, m, [](const std::uint8_t* q) { return load_le<double>(q); });
  return true;
}

bool decode_cdr_imu(const std::uint8_t* p, std::size_t n, ImuMessage& m, std::string& error) {
  if (n < 4 + 12) {
    error = fmt::format("{} bytes, fewer than a CDR sensor_msgs/msg/Imu header", n);
    return false;
  }
  // Encapsulation (DDS-XTypes 1.3, 7.6.3.1.2): 0x0000/0x0001 CDR (XCDR1) big/little endian,
  // 0x0006/0x0007 PLAIN_CDR2, where 8-byte values align to 4.
  const unsigned kind = (unsigned(p[0]) << 8) | p[1];
  if (kind != 0 && kind != 1 && kind != 6 && kind != 7) {
    error = fmt::format("encapsulation 0x{:04x}: expected CDR (0x0000, 0x0001) or plain CDR2 (0x0006, 0x0007)", kind);
    return false;
  }
  const bool little = kind & 1u;
  const std::size_t align8 = kind >= 6 ? 4 : 8;
  const std::uint8_t* d = p + 4;  // alignment counts from here
  const std::size_t body = n - 4;
  auto u32 = [&](std::size_t at) { return little ? load_le<std::uint32_t>(d + at) : load_be<std::uint32_t>(d + at); };
  const std::int32_t sec = static_cast<std::int32_t>(u32(0));
  const std::uint32_t nsec = u32(4);
  const std::uint32_t len = u32(8);  // with the NUL
  std::size_t at = 12 + static_cast<std::size_t>(len);
  if (len > body) {
    error = fmt::format("frame_id of {} bytes in a message of {}", len, n);
    return false;
  }
  at = (at + align8 - 1) / align8 * align8;
  if (body != at + 8 * kImuDoubles) {
    error = fmt::format("{} bytes, expected {} for a sensor_msgs/msg/Imu with a frame_id of {} bytes", n,
                        4 + at + 8 * kImuDoubles, len);
    return false;
  }
  m.stamp_ns = static_cast<std::int64_t>(sec) * 1000000000 + nsec;
  if (little)
    fill_imu(d + at, m, [](const std::uint8_t* q) { return load_le<double>(q); });
  else
    fill_imu(d + at, m, [](const std::uint8_t* q) { return load_be<double>(q); });
  return true;
}

void ImuClock::add(SampleSink& sink,
                   const ImuMessage& m,
                   std::int64_t receive_ns,
                   const LogReadOptions& options,
                   const std::function<std::string()>& where) {
  if (!told_) {
    told_ = true;
    use_receive_ = m.stamp_ns == 0;
    notify(options, use_receive_
                        ? fmt::format("{}: warning: the messages' header.stamp is 0: time from {}, when the message "
                                      "was received, not when it was measured",
                                      path_, receive_)
                        : fmt::format("{}: time from header.stamp, the driver's time of the sample; gx,gy,gz from "
                                      "angular_velocity, converted from rad/s to deg/s; ax,ay,az from "
                                      "linear_acceleration in m/s^2",
                                      path_));
  }
  if (!m.gyro_provided)
    throw Error(
        fmt::format("{}: {}: the message says it has no angular velocity (covariance[0] = -1)", path_, where()));
  if (use_receive_ && receive_ns < 0)
    throw Error(fmt::format("{}: {}: a message record without its time", path_, where()));
  sink.add(seconds_of_ns(use_receive_ ? receive_ns : m.stamp_ns), m.gyro_rad_s, m.accel_m_s2, 0, where);
}

std::size_t choose_imu_topic(const std::vector<TopicChoice>& topics,
                             const std::string& wanted,
                             const std::string& imu_type,
                             const std::string& path,
                             const LogReadOptions& options) {
  // Names come from the file: escaped before they reach a message.
  const auto shown = [](const std::string& name) { return clipped(name, 200); };
  std::vector<std::size_t> imu;
  for (std::size_t i = 0; i < topics.size(); ++i)
    if (topics[i].type == imu_type) imu.push_back(i);
  auto listing = [&] {
    std::string s;
    for (std::size_t i : imu)
      s += fmt::format("{}{}{}", s.empty() ? "" : ", ", shown(topics[i].name),
                       topics[i].messages ? fmt::format(" ({} messages)", topics[i].messages) : std::string());
    return s.empty() ? std::string("none") : s;
  };
  std::size_t chosen = topics.size();
  if (!wanted.empty()) {
    for (std::size_t i = 0; i < topics.size(); ++i)
      if (topics[i].name == wanted) chosen = i;
    if (chosen == topics.size())
      throw Error(fmt::format("{}: --topic {}: no such topic; the {} topics are: {}", path, clipped(wanted), imu_type,
                              listing()));
    if (topics[chosen].type != imu_type)
      throw Error(fmt::format("{}: --topic {}: the topic is {}, expected {}; the {} topics are: {}", path,
                              shown(wanted), clipped(topics[chosen].type), imu_type, imu_type, listing()));
  } else {
    if (imu.empty()) {
      std::string all;
      for (const auto& t : topics) all += fmt::format("{}{} ({})", all.empty() ? "" : ", ", t.name, t.type);
      throw Error(fmt::format("{}: no {} topic in the file; its topics are: {}", path, imu_type,
                              all.empty() ? std::string("none") : clipped(all, 400)));  // escaped by clipped
    }
    chosen = imu.front();
    for (std::size_t i : imu)
      if (topics[i].name.find("raw") != std::string::npos) {
        chosen = i;
        break;
      }
  }
  std::string others;
  for (std::size_t i : imu)
    if (i != chosen) others += fmt::format("{}{}", others.empty() ? "" : ", ", shown(topics[i].name));
  const bool raw = topics[chosen].name.find("raw") != std::string::npos;
  notify(options, fmt::format("{}: reading {} ({}){}{}", path, shown(topics[chosen].name), imu_type,
                              !wanted.empty() ? ""
                              : raw           ? ", the Imu topic whose name says raw"
                                              : ", the first Imu topic",
                              others.empty() ? "" : "; other Imu topics: " + others + " (choose with --topic)"));
  return chosen;
}

}  // namespace internal
}  // namespace gyrocal
