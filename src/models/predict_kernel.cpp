// The one-hidden-layer network over arrays of samples (vector_kernels.hpp). Compiled with
// -ffp-contract=fast (CMakeLists.txt): each a * b + c below is one fused multiply-add where the
// instruction set has one.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "vector_kernels.hpp"
#include "vector_lanes.hpp"

namespace gyrocal::internal {

using namespace lanes;

namespace {

constexpr double kClamp = 40.0;  // exp(+-40): the logistic unit is 0 or 1 to 4.3e-18
// exp(r) on |r| <= ln(2)/2: the polynomial of degree 9 through exp at the 10 Chebyshev nodes of
// that interval, highest power first (relative error 2.0e-14 in exact arithmetic).
constexpr double kExp[10] = {
    2.763264113294851e-06, 2.4884459759588766e-05, 0.00019841190646088097, 0.0013888801749631114, 0.008333333367313043,
    0.04166666704055213,   0.16666666666615643,    0.4999999999943859,     1.0000000000000013,    1.0000000000000135};
constexpr int kGroup = 5;  // hidden units per shared division

// g becomes exp(g) for g clamped to [-40, 40] (NaN stays NaN).
template <class VD, class VL>
[[gnu::always_inline]] inline void exp_lanes(VD& g) {
  const VD lo = VD{} - kClamp, hi = VD{} + kClamp;
  g = hi < g ? hi : g;  // these two selects are min and max that keep a NaN
  g = g < lo ? lo : g;
  VD r;
  VL k_bits;
  reduce_ln2(g, r, k_bits);  // k is in [-58, 58]
  g = VD{} + kExp[0];
  for (int i = 1; i < 10; ++i) g = g * r + kExp[i];
  times_2k(g, k_bits);
}

template <class VD, class VL>
[[gnu::always_inline]] inline void predict_lanes(const FoldedNetwork& f, const double* x[3], double* y[3]) {
  VD x0, x1, x2;
  load(x0, x[0]);
  load(x1, x[1]);
  load(x2, x[2]);
  VD y0 = VD{} + f.b2[0], y1 = VD{} + f.b2[1], y2 = VD{} + f.b2[2];
  const int H = f.hidden;
  for (int first = 0; first < H; first += kGroup) {
    const int m = std::min(kGroup, H - first);
    VD q[kGroup], before[kGroup];  // 1 + exp(g_h), and the product of those before h
    VD product = VD{} + 1.0;
    for (int j = 0; j < m; ++j) {
      const std::size_t h = static_cast<std::size_t>(first + j);
      const double* w = f.w1.data() + 3 * h;
      VD e = ((f.b1[h] + w[0] * x0) + w[1] * x1) + w[2] * x2;
      exp_lanes<VD, VL>(e);
      q[j] = 1.0 + e;
      before[j] = product;
      product = product * q[j];
    }
    VD rest = 1.0 / product;  // 1 / (q_0 ... q_j) as j goes down
    for (int j = m - 1; j >= 0; --j) {
      const std::size_t h = static_cast<std::size_t>(first + j);
      const VD s = rest * before[j];  // 1 / q_j
      rest = rest * q[j];
      y0 = y0 + f.w2[h] * s;
      y1 = y1 + f.w2[static_cast<std::size_t>(H) + h] * s;
      y2 = y2 + f.w2[2 * static_cast<std::size_t>(H) + h] * s;
    }
  }
  store(y[0], y0);
  store(y[1], y1);
  store(y[2], y2);
}

template <class VD, class VL>
[[gnu::always_inline]] inline void predict_body(const FoldedNetwork& f,
                                                const double* const in[3],
                                                double* const out[3],
                                                std::size_t n) {
  constexpr std::size_t W = sizeof(VD) / sizeof(double);
  std::size_t s = 0;
  for (; s + W <= n; s += W) {
    const double* x[3] = {in[0] + s, in[1] + s, in[2] + s};
    double* y[3] = {out[0] + s, out[1] + s, out[2] + s};
    predict_lanes<VD, VL>(f, x, y);
  }
  if (s < n) {  // the tail through one padded vector: the same operations as the others
    double pad_in[3][W] = {}, pad_out[3][W] = {};
    for (int k = 0; k < 3; ++k) std::copy(in[k] + s, in[k] + n, pad_in[k]);
    const double* x[3] = {pad_in[0], pad_in[1], pad_in[2]};
    double* y[3] = {pad_out[0], pad_out[1], pad_out[2]};
    predict_lanes<VD, VL>(f, x, y);
    for (int k = 0; k < 3; ++k) std::copy(pad_out[k], pad_out[k] + (n - s), out[k] + s);
  }
}

void predict_portable(const FoldedNetwork& f, const double* const in[3], double* const out[3], std::size_t n) {
  predict_body<V2d, V2l>(f, in, out, n);
}

#if defined(__x86_64__)
__attribute__((target("avx2,fma"))) void predict_avx2(const FoldedNetwork& f,
                                                      const double* const in[3],
                                                      double* const out[3],
                                                      std::size_t n) {
  predict_body<V4d, V4l>(f, in, out, n);
}
__attribute__((target("avx512f"))) void predict_avx512(const FoldedNetwork& f,
                                                       const double* const in[3],
                                                       double* const out[3],
                                                       std::size_t n) {
  predict_body<V8d, V8l>(f, in, out, n);
}
#endif

}  // namespace

FoldedNetwork fold_network(const double* theta,
                           int hidden,
                           const double in_min[3],
                           const double in_max[3],
                           const double out_min[3],
                           const double out_max[3]) {
  const std::size_t H = static_cast<std::size_t>(hidden);
  const double* W1 = theta;
  const double* b1 = theta + 3 * H;
  const double* W2 = theta + 4 * H;
  const double* b2 = theta + 7 * H;
  // Input: u_i = a_i x_i + c_i; a unit's g = -2 (b1 + W1 u), so that tanh(z) = 2 / (1 + exp(g)) - 1.
  double a[3], c[3];
  for (int i = 0; i < 3; ++i) {
    const double range = in_max[i] - in_min[i];
    a[i] = range > 0 ? 2.0 / range : 0.0;
    c[i] = range > 0 ? -2.0 * in_min[i] / range - 1.0 : 0.0;
  }
  FoldedNetwork f;
  f.hidden = hidden;
  f.w1.resize(3 * H);
  f.b1.resize(H);
  f.w2.resize(3 * H);
  f.b2.resize(3);
  for (std::size_t h = 0; h < H; ++h) {
    double bias = b1[h];
    for (std::size_t i = 0; i < 3; ++i) {
      f.w1[3 * h + i] = -2.0 * W1[3 * h + i] * a[i];
      bias += W1[3 * h + i] * c[i];
    }
    f.b1[h] = -2.0 * bias;
  }
  // Output: y_k = lo_k + (v_k + 1) half_k, v_k = b2_k + sum_h W2_kh (2 s_h - 1).
  for (std::size_t k = 0; k < 3; ++k) {
    const double half = 0.5 * (out_max[k] - out_min[k]);
    double bias = b2[k] + 1.0;
    for (std::size_t h = 0; h < H; ++h) {
      f.w2[k * H + h] = 2.0 * half * W2[k * H + h];
      bias -= W2[k * H + h];
    }
    f.b2[k] = out_min[k] + half * bias;
  }
  return f;
}

std::vector<double> predict_error_bound(const FoldedNetwork& f, double max_abs_input) {
  constexpr double u = std::numeric_limits<double>::epsilon() / 2;
  // One unit s = 1 / (1 + e) moves by at most a quarter of the relative error of e (the
  // polynomial, 4 roundings in the reduction and the scaling) and of the absolute error of g (3
  // roundings of |b1| + sum |w1| |x|); 1 / q from the shared division carries at most 2 kGroup
  // roundings; the clamp moves s by at most exp(-40). The outputs' sum adds H + 1 roundings.
  const std::size_t H = static_cast<std::size_t>(f.hidden);
  std::vector<double> unit(H);
  for (std::size_t h = 0; h < H; ++h) {
    const double g = std::abs(f.b1[h]) +
                     max_abs_input * (std::abs(f.w1[3 * h]) + std::abs(f.w1[3 * h + 1]) + std::abs(f.w1[3 * h + 2]));
    unit[h] = (kPredictExpError + 6 * u + 4 * u * g) / 4 + 2 * kGroup * u + 4.3e-18;
  }
  std::vector<double> bound(3);
  for (std::size_t k = 0; k < 3; ++k) {
    double weights = 0, error = 0;
    for (std::size_t h = 0; h < H; ++h) {
      weights += std::abs(f.w2[k * H + h]);
      error += std::abs(f.w2[k * H + h]) * unit[h];
    }
    bound[k] = error + static_cast<double>(H + 1) * u * (std::abs(f.b2[k]) + weights);
  }
  return bound;
}

void predict_folded(
    const FoldedNetwork& f, const double* const in[3], double* const out[3], std::size_t n, VectorPath path) {
  if (!vector_path_supported(path)) path = best_vector_path();
#if defined(__x86_64__)
  if (path == VectorPath::avx512) return predict_avx512(f, in, out, n);
  if (path == VectorPath::avx2) return predict_avx2(f, in, out, n);
#endif
  predict_portable(f, in, out, n);
}

}  // namespace gyrocal::internal
