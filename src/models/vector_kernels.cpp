// Compiled with -ffp-contract=off (CMakeLists.txt): no path may fuse a multiply and an add that
// another path rounds twice.
#include "vector_kernels.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>

#include "vector_lanes.hpp"

namespace gyrocal::internal {

using namespace lanes;

namespace {

constexpr double kClamp = 20.0;  // tanh(20) = 1 - 8.5e-18, which rounds to 1
// 1/k! for k = 12 down to 1.
constexpr double kTaylor[12] = {1.0 / 479001600.0, 1.0 / 39916800.0, 1.0 / 3628800.0, 1.0 / 362880.0,
                                1.0 / 40320.0,     1.0 / 5040.0,     1.0 / 720.0,     1.0 / 120.0,
                                1.0 / 24.0,        1.0 / 6.0,        1.0 / 2.0,       1.0};

// z becomes tanh(z), lane by lane.
template <class VD, class VL>
[[gnu::always_inline]] inline void tanh_lanes(VD& z) {
  const VL sign = VL{} + static_cast<long long>(std::uint64_t{1} << 63);
  const VL bits = __builtin_bit_cast(VL, z);
  VD a = __builtin_bit_cast(VD, bits & ~sign);
  const VL big = a > kClamp;  // false for NaN, which goes through as NaN
  a = __builtin_bit_cast(VD, (big & __builtin_bit_cast(VL, VD{} + kClamp)) | (~big & __builtin_bit_cast(VL, a)));
  VD r;
  VL k_bits;
  reduce_ln2(a * -2.0, r, k_bits);  // k is in [-58, 0]
  VD e = VD{} + kTaylor[0];
  for (int i = 1; i < 12; ++i) e = e * r + kTaylor[i];
  e = e * r + 1.0;
  times_2k(e, k_bits);
  const VD t = (1.0 - e) / (1.0 + e);
  z = __builtin_bit_cast(VD, __builtin_bit_cast(VL, t) | (bits & sign));
}

template <class VD, class VL>
[[gnu::always_inline]] inline void tanh_body(const double* in, double* out, std::size_t n) {
  constexpr std::size_t W = sizeof(VD) / sizeof(double);
  std::size_t s = 0;
  VD v;
  for (; s + W <= n; s += W) {
    load(v, in + s);
    tanh_lanes<VD, VL>(v);
    store(out + s, v);
  }
  if (s < n) {
    double pad[W] = {};
    std::copy(in + s, in + n, pad);
    load(v, pad);
    tanh_lanes<VD, VL>(v);
    store(pad, v);
    std::copy(pad, pad + (n - s), out + s);
  }
}

void tanh_portable(const double* in, double* out, std::size_t n) { tanh_body<V2d, V2l>(in, out, n); }

#if defined(__x86_64__)
__attribute__((target("avx2"))) void tanh_avx2(const double* in, double* out, std::size_t n) {
  tanh_body<V4d, V4l>(in, out, n);
}
__attribute__((target("avx512f"))) void tanh_avx512(const double* in, double* out, std::size_t n) {
  tanh_body<V8d, V8l>(in, out, n);
}
#endif

VectorPath detect() {
#if defined(__x86_64__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return VectorPath::avx512;
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return VectorPath::avx2;
#endif
  return VectorPath::portable;
}

}  // namespace

VectorPath best_vector_path() {
  static const VectorPath path = detect();
  return path;
}

bool vector_path_supported(VectorPath path) { return static_cast<int>(path) <= static_cast<int>(best_vector_path()); }

std::string_view vector_path_name(VectorPath path) {
  switch (path) {
    case VectorPath::avx512:
      return "AVX-512";
    case VectorPath::avx2:
      return "AVX2";
    case VectorPath::portable:
      break;
  }
  return "portable (SSE2)";
}

void tanh_array(const double* in, double* out, std::size_t n, VectorPath path) {
  if (!vector_path_supported(path)) path = best_vector_path();
#if defined(__x86_64__)
  if (path == VectorPath::avx512) return tanh_avx512(in, out, n);
  if (path == VectorPath::avx2) return tanh_avx2(in, out, n);
#endif
  tanh_portable(in, out, n);
}

}  // namespace gyrocal::internal
