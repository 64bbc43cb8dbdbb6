// The chunks' decompressors: Debian's libbz2, liblz4 (frame format) and libzstd, each into exactly
// the size its chunk claims.
#include <algorithm>
#include <bzlib.h>
#include <fmt/format.h>
#include <lz4frame.h>
#include <zstd.h>

#include "binary_internal.hpp"

namespace gyrocal::internal {

namespace {
void check_size(std::size_t size, const Where& where) {
  if (size > kMaxChunkBytes)
    where.fail(
        fmt::format("a compressed chunk claims {} bytes uncompressed, more than the {} MiB a chunk may "
                    "hold: a corrupt chunk",
                    size, kMaxChunkBytes >> 20));
}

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

[[noreturn]] void corrupt(
    const char* kind, const std::string& what, std::size_t produced, std::size_t size, const Where& where) {
  where.fail(fmt::format("corrupt {} chunk ({}{} bytes out, of the {} it should hold): expected a whole {} stream",
                         kind, what.empty() ? "" : what + ", ", produced, size, kind));
}

void decompress_bz2(
    const std::uint8_t* in, std::size_t n, std::vector<std::uint8_t>& out, std::size_t size, const Where& where) {
  if (n > 0xffffffffu) where.fail("a bz2 chunk over 4 GiB: expected a chunk of a few MiB");
  Output o(out, size, n);
  bz_stream z{};
  if (BZ2_bzDecompressInit(&z, 0, 0) != BZ_OK) where.fail("cannot start a bz2 decompressor");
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
  if (rc != BZ_STREAM_END || !error.empty() || o.produced != size) corrupt("bz2", error, o.produced, size, where);
}

void decompress_lz4_frame(
    const std::uint8_t* in, std::size_t n, std::vector<std::uint8_t>& out, std::size_t size, const Where& where) {
  Output o(out, size, n);
  LZ4F_dctx* ctx = nullptr;
  if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) where.fail("cannot start an lz4 decompressor");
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
  if (!error.empty() || o.produced != size) corrupt("lz4", error, o.produced, size, where);
}

void decompress_zstd(
    const std::uint8_t* in, std::size_t n, std::vector<std::uint8_t>& out, std::size_t size, const Where& where) {
  // A frame that states its size must state the chunk's: checked before anything is allocated.
  const unsigned long long stated = ZSTD_getFrameContentSize(in, n);
  if (stated != ZSTD_CONTENTSIZE_UNKNOWN && stated != ZSTD_CONTENTSIZE_ERROR && stated != size)
    corrupt("zstd", fmt::format("its frame says {} bytes", stated), 0, size, where);
  Output o(out, size, n);
  // One decompression context per thread, reset for each chunk.
  struct Context {
    ZSTD_DCtx* ctx = ZSTD_createDCtx();
    ~Context() { ZSTD_freeDCtx(ctx); }
  };
  static thread_local Context context;
  ZSTD_DCtx* ctx = context.ctx;
  if (!ctx) where.fail("cannot start a zstd decompressor");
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
  if (!error.empty() || o.produced != size) corrupt("zstd", error, o.produced, size, where);
}

}  // namespace

std::optional<Compression> compression_named(std::string_view name) {
  if (name.empty() || name == "none") return Compression::none;
  if (name == "bz2") return Compression::bz2;
  if (name == "lz4") return Compression::lz4;
  if (name == "zstd") return Compression::zstd;
  return std::nullopt;
}

void decompress(Compression compression,
                std::span<const std::uint8_t> in,
                std::size_t size,
                std::vector<std::uint8_t>& out,
                const Where& where) {
  if (compression != Compression::none) check_size(size, where);
  switch (compression) {
    case Compression::none:
      if (in.size() != size)
        where.fail(fmt::format("an uncompressed chunk of {} bytes that says it holds {}", in.size(), size));
      out.assign(in.begin(), in.end());
      return;
    case Compression::bz2:
      return decompress_bz2(in.data(), in.size(), out, size, where);
    case Compression::lz4:
      return decompress_lz4_frame(in.data(), in.size(), out, size, where);
    case Compression::zstd:
      return decompress_zstd(in.data(), in.size(), out, size, where);
  }
}

}  // namespace gyrocal::internal
