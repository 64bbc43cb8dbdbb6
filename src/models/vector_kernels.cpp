// Compiled with -ffp-contract=off (CMakeLists.txt): no path may fuse a multiply and an add that
// another path rounds twice.
#include "vector_kernels.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "gyrocal/core/enum_table.hpp"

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

// kGramLanes partial sums of one entry, as vectors of the path's width.
template <class VD>
struct Lanes8 {
  static constexpr std::size_t kWidth = sizeof(VD) / sizeof(double);
  static constexpr std::size_t kParts = kGramLanes / kWidth;
  VD v[kParts];
};

// S(p, q) += sum_r B(r, p) B(r, q) for p >= q, in blocks of four rows p of S that share the
// loads of column q.
template <class VD>
[[gnu::always_inline]] inline void gram_body(
    const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds) {
  using L = Lanes8<VD>;
  constexpr std::size_t kBlock = 4;
  for (std::size_t q = 0; q < cols; ++q) {
    const double* bq = B + q * ldb;
    for (std::size_t p0 = q; p0 < cols; p0 += kBlock) {
      const std::size_t width = std::min(kBlock, cols - p0);
      L acc[kBlock];
      for (L& a : acc)
        for (VD& v : a.v) v = VD{};
      for (std::size_t r = 0; r < rows; r += kGramLanes) {
        VD x[L::kParts];
        for (std::size_t k = 0; k < L::kParts; ++k) load(x[k], bq + r + k * L::kWidth);
        for (std::size_t b = 0; b < width; ++b) {
          const double* bp = B + (p0 + b) * ldb + r;
          for (std::size_t k = 0; k < L::kParts; ++k) {
            VD y;
            load(y, bp + k * L::kWidth);
            acc[b].v[k] += y * x[k];
          }
        }
      }
      for (std::size_t b = 0; b < width; ++b) {
        double lane[kGramLanes];
        for (std::size_t k = 0; k < L::kParts; ++k) store(lane + k * L::kWidth, acc[b].v[k]);
        S[q * lds + p0 + b] +=
            ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
      }
    }
  }
}

void gram_portable(const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds) {
  gram_body<V2d>(B, rows, cols, ldb, S, lds);
}

// Column j of the factor: scaled by its pivot's root and mirrored into row j of the upper
// triangle. False where the pivot is not positive.
[[gnu::always_inline]] inline bool cholesky_column(double* A, std::size_t n, std::size_t lda, std::size_t j) {
  double* col = A + j * lda;
  const double d = col[j];
  if (!(d > 0)) return false;
  const double l = std::sqrt(d);
  col[j] = l;
  for (std::size_t i = j + 1; i < n; ++i) col[i] /= l;
  for (std::size_t i = j + 1; i < n; ++i) A[i * lda + j] = col[i];
  return true;
}

// Columns k in [from, to) minus column j times its entry in row k, from row k down.
[[gnu::always_inline]] inline void cholesky_update(
    double* A, std::size_t n, std::size_t lda, std::size_t j, std::size_t from, std::size_t to) {
  const double* col = A + j * lda;
  for (std::size_t k = from; k < to; ++k) {
    double* __restrict target = A + k * lda;
    const double f = col[k];
    for (std::size_t i = k; i < n; ++i) target[i] -= col[i] * f;
  }
}

// Right-looking, in panels of four columns: each panel is factored column by column, then the
// later columns take its four updates in one pass, in the panel's order, so that every entry sees
// the same operations in the same order as unblocked. Then L y = b forward and L^T x = y backward,
// each by column updates.
[[gnu::always_inline]] inline bool cholesky_body(
    double* A, std::size_t n, std::size_t lda, const double* b, double* x) {
  constexpr std::size_t kPanel = 4;
  for (std::size_t j0 = 0; j0 < n; j0 += kPanel) {
    const std::size_t j1 = std::min(n, j0 + kPanel);
    for (std::size_t j = j0; j < j1; ++j) {
      if (!cholesky_column(A, n, lda, j)) return false;
      cholesky_update(A, n, lda, j, j + 1, j1);
    }
    if (j1 - j0 < kPanel) {
      for (std::size_t j = j0; j < j1; ++j) cholesky_update(A, n, lda, j, j1, n);
      continue;
    }
    const double *c0 = A + j0 * lda, *c1 = c0 + lda, *c2 = c1 + lda, *c3 = c2 + lda;
    for (std::size_t k = j1; k < n; ++k) {
      double* __restrict target = A + k * lda;
      const double f0 = c0[k], f1 = c1[k], f2 = c2[k], f3 = c3[k];
      for (std::size_t i = k; i < n; ++i) {
        double v = target[i];
        v -= c0[i] * f0;
        v -= c1[i] * f1;
        v -= c2[i] * f2;
        v -= c3[i] * f3;
        target[i] = v;
      }
    }
  }
  std::copy(b, b + n, x);
  for (std::size_t j = 0; j < n; ++j) {  // L y = b: column j of L below the diagonal
    const double* col = A + j * lda;
    x[j] /= col[j];
    const double xj = x[j];
    for (std::size_t i = j + 1; i < n; ++i) x[i] -= col[i] * xj;
  }
  for (std::size_t j = n; j-- > 0;) {  // L^T x = y: column j of L^T above the diagonal
    const double* col = A + j * lda;
    x[j] /= col[j];
    const double xj = x[j];
    for (std::size_t i = 0; i < j; ++i) x[i] -= col[i] * xj;
  }
  return true;
}

bool cholesky_portable(double* A, std::size_t n, std::size_t lda, const double* b, double* x) {
  return cholesky_body(A, n, lda, b, x);
}

#if defined(__x86_64__)
__attribute__((target("avx2"))) void tanh_avx2(const double* in, double* out, std::size_t n) {
  tanh_body<V4d, V4l>(in, out, n);
}
__attribute__((target("avx512f"))) void tanh_avx512(const double* in, double* out, std::size_t n) {
  tanh_body<V8d, V8l>(in, out, n);
}
__attribute__((target("avx2"))) void gram_avx2(
    const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds) {
  gram_body<V4d>(B, rows, cols, ldb, S, lds);
}
__attribute__((target("avx512f"))) void gram_avx512(
    const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds) {
  gram_body<V8d>(B, rows, cols, ldb, S, lds);
}
__attribute__((target("avx2"))) bool cholesky_avx2(
    double* A, std::size_t n, std::size_t lda, const double* b, double* x) {
  return cholesky_body(A, n, lda, b, x);
}
__attribute__((target("avx512f"))) bool cholesky_avx512(
    double* A, std::size_t n, std::size_t lda, const double* b, double* x) {
  return cholesky_body(A, n, lda, b, x);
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

namespace {

constexpr EnumTable<VectorPath, 3> kVectorPaths{
    "vector path",
    {{{VectorPath::portable, "portable (SSE2)"}, {VectorPath::avx2, "AVX2"}, {VectorPath::avx512, "AVX-512"}}}};

}  // namespace

std::string_view vector_path_name(VectorPath path) { return kVectorPaths.name(path); }

void tanh_array(const double* in, double* out, std::size_t n, VectorPath path) {
  if (!vector_path_supported(path)) path = best_vector_path();
#if defined(__x86_64__)
  if (path == VectorPath::avx512) return tanh_avx512(in, out, n);
  if (path == VectorPath::avx2) return tanh_avx2(in, out, n);
#endif
  tanh_portable(in, out, n);
}

void gram_lower(
    const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds, VectorPath path) {
  if (!vector_path_supported(path)) path = best_vector_path();
#if defined(__x86_64__)
  if (path == VectorPath::avx512) return gram_avx512(B, rows, cols, ldb, S, lds);
  if (path == VectorPath::avx2) return gram_avx2(B, rows, cols, ldb, S, lds);
#endif
  gram_portable(B, rows, cols, ldb, S, lds);
}

bool cholesky_solve(double* A, std::size_t n, std::size_t lda, const double* b, double* x, VectorPath path) {
  if (!vector_path_supported(path)) path = best_vector_path();
#if defined(__x86_64__)
  if (path == VectorPath::avx512) return cholesky_avx512(A, n, lda, b, x);
  if (path == VectorPath::avx2) return cholesky_avx2(A, n, lda, b, x);
#endif
  return cholesky_portable(A, n, lda, b, x);
}

}  // namespace gyrocal::internal
