// The lane types and loads of the vector kernels (vector_kernels.cpp, predict_kernel.cpp): GCC
// vector extensions (also clang's), which each kernel's target attribute compiles to SSE2, AVX2
// or AVX-512. The helpers take vectors by reference (a wide vector passed by value in a function
// compiled for another instruction set would change the calling convention) and are inlined.
#pragma once

#include <cstring>

namespace gyrocal::internal::lanes {

using V2d = double __attribute__((vector_size(16)));
using V2l = long long __attribute__((vector_size(16)));
#if defined(__x86_64__)
using V4d = double __attribute__((vector_size(32)));
using V4l = long long __attribute__((vector_size(32)));
using V8d = double __attribute__((vector_size(64)));
using V8l = long long __attribute__((vector_size(64)));
#endif

template <class VD>
[[gnu::always_inline]] inline void load(VD& v, const double* p) {
  std::memcpy(&v, p, sizeof v);
}

template <class VD>
[[gnu::always_inline]] inline void store(double* p, const VD& v) {
  std::memcpy(p, &v, sizeof v);
}

// exp(x) = 2^k exp(r), x = k ln 2 + r, |r| <= ln(2) / 2: ln 2 in two parts, the first with 11
// trailing zero bits so that k * kLn2Hi is exact for |k| < 2^11 (W. J. Cody, W. Waite, "Software
// Manual for the Elementary Functions", 1980). k is rounded by adding 1.5 * 2^52, which leaves it
// in the low bits of the sum.
inline constexpr double kLog2e = 1.4426950408889634;
inline constexpr double kLn2Hi = 6.93147180369123816490e-01;
inline constexpr double kLn2Lo = 1.90821492927058770002e-10;
inline constexpr double kRound = 6755399441055744.0;

// Each file that includes this compiles these with its own contraction setting: internal
// linkage keeps the two files' versions apart.
namespace {

// r for x, and the bits that hold k.
template <class VD, class VL>
[[gnu::always_inline]] inline void reduce_ln2(const VD& x, VD& r, VL& k_bits) {
  VD k = x * kLog2e + kRound;
  k_bits = __builtin_bit_cast(VL, k);
  k = k - kRound;
  r = (x - k * kLn2Hi) - k * kLn2Lo;
}

// p times 2^k, for the k of reduce_ln2 (a normal power: |k| < 1022).
template <class VD, class VL>
[[gnu::always_inline]] inline void times_2k(VD& p, const VL& k_bits) {
  p = p * __builtin_bit_cast(VD, (k_bits + 1023) << 52);
}

}  // namespace

}  // namespace gyrocal::internal::lanes
