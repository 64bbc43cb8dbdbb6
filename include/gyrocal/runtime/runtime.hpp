// The compensation runtime: header-only, standard library only (<cstdint>), no heap, no
// exceptions, no Eigen. It evaluates every model type in double (f64), float (f32) and fixed point
// (q31), with the kernels of kernels.inc (floating point), kernels_fixed.inc (q31) and
// kernels_common.inc, the same text that `gyrocal export --format c` writes
// into a firmware header: the host runs the chip's code. The library's linear, linear-asym, poly
// and table models compensate through these f64 kernels, so the host's compensation and the
// chip's are one definition; the network evaluates by its own vector kernels
// (src/models/vector_kernels.hpp), held to the nn kernel by the golden vectors of its headers.
//
//   gyrocal::runtime::f64::linear_model m = {...};
//   unsigned flags = gyrocal::runtime::f64::linear(&m, raw_dps, rate_dps);
//
// The model structures hold pointers to their tables (knots, weights), which the caller keeps
// alive; gyrocal's exporter fills them from a model file (deploy/export.hpp).
#pragma once

#include <cstdint>

namespace gyrocal::runtime {

// Flags returned by every kernel.
inline constexpr unsigned kBlindX = 1u, kBlindY = 2u, kBlindZ = 4u;  // axis mapped to 0 in the blind zone
inline constexpr unsigned kOutOfRange = 8u;  // not evaluable here; the rate is the linear inverse

// NOLINTBEGIN: the kernels are C99 text shared with the exported headers
#define GR_FN(name) name
#define GR_C(value) static_cast<GR_REAL>(value)
#define GR_OUT_OF_RANGE kOutOfRange
#define GR_NULL nullptr  // the exported C has 0

namespace f64 {
// Newton's method of poly stops when its step is below this share of (1 + |w|).
inline constexpr double poly_tolerance = 1e-12;
#define GR_REAL double
#define GR_EXP_TERMS 13
inline constexpr int exp_terms = GR_EXP_TERMS;  // the degree of tanh's exponential polynomial
// The common section first: the kernels use its constants.
// clang-format off
#include "gyrocal/runtime/kernels_common.inc"  // IWYU pragma: keep
#include "gyrocal/runtime/kernels.inc"         // IWYU pragma: keep
// clang-format on
#undef GR_REAL
#undef GR_EXP_TERMS
}  // namespace f64

namespace f32 {
inline constexpr float poly_tolerance = 4e-6F;
#define GR_REAL float
#define GR_EXP_TERMS 7
inline constexpr int exp_terms = GR_EXP_TERMS;
// The common section first: the kernels use its constants.
// clang-format off
#include "gyrocal/runtime/kernels_common.inc"  // IWYU pragma: keep
#include "gyrocal/runtime/kernels.inc"         // IWYU pragma: keep
// clang-format on
#undef GR_REAL
#undef GR_EXP_TERMS
}  // namespace f32

// The fixed-point kernels (int16 counts in, int32 rates in 2^-16 deg/s out), once.
namespace q31 {
// clang-format off
#include "gyrocal/runtime/kernels_common.inc"  // IWYU pragma: keep
#include "gyrocal/runtime/kernels_fixed.inc"   // IWYU pragma: keep
// clang-format on
}  // namespace q31

#undef GR_FN
#undef GR_C
#undef GR_OUT_OF_RANGE
#undef GR_NULL
// NOLINTEND

}  // namespace gyrocal::runtime
