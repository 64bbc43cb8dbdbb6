// CRC-32 (ISO-HDLC), as MCAP's chunks carry it: by carry-less multiplication where the CPU has it,
// else by slicing by 8; and bytewise, the definition.
#include <array>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "binary_internal.hpp"

namespace gyrocal::internal {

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

}  // namespace gyrocal::internal
