// The building blocks of a model's numeric forms (src/deploy/form_*.cpp): the C text of numbers,
// the runtime's kernels by real type, and the two bases of a form, floating point and fixed point.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fmt/format.h>
#include <initializer_list>
#include <limits>
#include <string>
#include <type_traits>

#include "gyrocal/core/error.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/runtime/runtime.hpp"

namespace gyrocal {

namespace rt = runtime;

// ---------------------------------------------------------------- C text of numbers

// Every digit the type holds; a number that is not finite is refused (a header cannot hold it).
std::string c_double(double v);
std::string c_float(float v);
inline std::string c_real(double v) { return c_double(v); }
inline std::string c_real(float v) { return c_float(v); }
std::string c_i64(std::int64_t v);
std::string c_i32(std::int32_t v);

// "{a, b, c}" with each element in format.
template <class T, class F>
std::string c_list(const T* v, std::size_t n, F format) {
  std::string s = "{";
  for (std::size_t i = 0; i < n; ++i) s += (i ? ", " : "") + format(v[i]);
  return s + "}";
}
template <class R>
std::string reals(const R* v, std::size_t n) {
  return c_list(v, n, [](R x) { return c_real(x); });
}
std::string i64s(const std::int64_t* v, std::size_t n);
std::string i32s(const std::int32_t* v, std::size_t n);
std::string uints(const unsigned* v, std::size_t n);

template <class R>
const char* c_type() {
  return std::is_same_v<R, double> ? "double" : "float";
}

// True when the offsets increase. The forms write each structure's C initialiser by position;
// each form file asserts that its structure's fields have the order it writes them in, so that a
// field moved in kernels.inc breaks the build instead of swapping two numbers in every header.
constexpr bool in_order(std::initializer_list<std::size_t> offsets) {
  std::size_t last = 0;
  bool first = true;
  for (std::size_t o : offsets) {
    if (!first && !(o > last)) return false;
    last = o;
    first = false;
  }
  return true;
}

// "static const PREFIX_TYPE PREFIX_model = INIT;"
std::string model_init(const std::string& prefix, const std::string& type, const std::string& init);

// ---------------------------------------------------------------- model numbers in a form

// A model number in the form's type; one that the type cannot hold is refused.
template <class R>
R real_of(double v) {
  if (!std::isfinite(v) || std::abs(v) > static_cast<double>(std::numeric_limits<R>::max()))
    throw Error(fmt::format("a model number ({:g}) does not fit in a {}: this form cannot hold the model", v,
                            std::is_same_v<R, double> ? "double" : "float"));
  return static_cast<R>(v);
}

// Row-major copy of a 3x3 matrix.
template <class R>
void put9(R out[9], const Eigen::Matrix3d& m) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = real_of<R>(m(r, c));
}
template <class R>
void put3(R out[3], const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) out[i] = real_of<R>(v[i]);
}

Eigen::Matrix3d inverse(const Eigen::Matrix3d& m);

// An input in the form's type: beyond its range, its largest value (a float cast of a double it
// cannot hold would be undefined).
template <class R>
R to_real(double v) {
  const double limit = static_cast<double>(std::numeric_limits<R>::max());
  return static_cast<R>(std::isnan(v) ? v : std::clamp(v, -limit, limit));
}

// ---------------------------------------------------------------- the runtime's kernels by type

template <class R>
struct Rt;
template <>
struct Rt<double> {
  using LinearModelData = rt::f64::linear_model;
  using AsymModelData = rt::f64::asym_model;
  using PolyModelData = rt::f64::poly_model;
  using TableModelData = rt::f64::table_model;
  using NnModelData = rt::f64::nn_model;
  static unsigned run(const LinearModelData* m, const double* in, double* out) { return rt::f64::linear(m, in, out); }
  static unsigned run(const AsymModelData* m, const double* in, double* out) { return rt::f64::asym(m, in, out); }
  static unsigned run(const PolyModelData* m, const double* in, double* out) { return rt::f64::poly(m, in, out); }
  static unsigned run(const TableModelData* m, const double* in, double* out) { return rt::f64::table(m, in, out); }
  static unsigned run(const NnModelData* m, const double* in, double* out) { return rt::f64::nn(m, in, out); }
  static constexpr double kTolerance = rt::f64::poly_tolerance;
};
template <>
struct Rt<float> {
  using LinearModelData = rt::f32::linear_model;
  using AsymModelData = rt::f32::asym_model;
  using PolyModelData = rt::f32::poly_model;
  using TableModelData = rt::f32::table_model;
  using NnModelData = rt::f32::nn_model;
  static unsigned run(const LinearModelData* m, const float* in, float* out) { return rt::f32::linear(m, in, out); }
  static unsigned run(const AsymModelData* m, const float* in, float* out) { return rt::f32::asym(m, in, out); }
  static unsigned run(const PolyModelData* m, const float* in, float* out) { return rt::f32::poly(m, in, out); }
  static unsigned run(const TableModelData* m, const float* in, float* out) { return rt::f32::table(m, in, out); }
  static unsigned run(const NnModelData* m, const float* in, float* out) { return rt::f32::nn(m, in, out); }
  static constexpr float kTolerance = rt::f32::poly_tolerance;
};

// ---------------------------------------------------------------- the two kinds of form

// A floating-point form: M is the runtime's model structure.
template <class R, class M>
class RealCompensator : public Compensator {
 public:
  unsigned evaluate(const double raw_dps[3], double rate_dps[3]) const override {
    const R in[3] = {to_real<R>(raw_dps[0]), to_real<R>(raw_dps[1]), to_real<R>(raw_dps[2])};
    R out[3];
    const unsigned flags = Rt<R>::run(&model_data, in, out);
    for (int i = 0; i < 3; ++i) rate_dps[i] = out[i];
    return flags;
  }
  unsigned evaluate_q(const std::int16_t*, std::int32_t*) const override {
    throw Error("internal: a floating-point form has no fixed-point evaluation");
  }
  unsigned evaluate_q_less(const std::int16_t*, const std::int64_t*, std::int32_t*) const override {
    throw Error("internal: a floating-point form has no fixed-point evaluation");
  }

 protected:
  M model_data{};  // the runtime structure of the model
};

// The runtime's fixed-point kernels by model structure: the kernel, and the kernel of the counts
// less an offset (the thermal part's).
#define GYROCAL_Q_KERNEL(name)                                                                         \
  inline unsigned q_run(const rt::q31::name##_model* m, const std::int16_t* c, std::int32_t* out) {    \
    return rt::q31::name(m, c, out);                                                                   \
  }                                                                                                    \
  inline unsigned q_less(const rt::q31::name##_model* m, const std::int16_t* c, const std::int64_t* o, \
                         std::int32_t* out) {                                                          \
    return rt::q31::name##_less(m, c, o, out);                                                         \
  }
GYROCAL_Q_KERNEL(q_linear)
GYROCAL_Q_KERNEL(q_asym)
GYROCAL_Q_KERNEL(q_poly)
GYROCAL_Q_KERNEL(q_table)
GYROCAL_Q_KERNEL(q_nn)
#undef GYROCAL_Q_KERNEL

// A fixed-point (q31) form: M is the runtime's model structure.
template <class M>
class FixedCompensator : public Compensator {
 public:
  unsigned evaluate(const double*, double*) const override {
    throw Error("internal: the q31 form evaluates counts (evaluate_q)");
  }
  unsigned evaluate_q(const std::int16_t* c, std::int32_t* out) const override { return q_run(&model_data, c, out); }
  unsigned evaluate_q_less(const std::int16_t* c, const std::int64_t* o, std::int32_t* out) const override {
    return q_less(&model_data, c, o, out);
  }

 protected:
  M model_data{};  // the runtime structure of the model
};

// ---------------------------------------------------------------- fixed point

// Fixed-point rates inside poly and table: 2^-24 deg/s.
constexpr int kInternalFractionBits = 24;

// round(v), refused with what's name when it does not fit in the type.
std::int64_t round_to_i64(double v, const std::string& what);
std::int32_t round_to_i32(double v, const std::string& what);

// out = round((A c - offset) / 2^shift) in units of 2^-frac: A in (units of out) per count, with the
// largest shift that keeps every coefficient below 2^30.
rt::q31::q_affine make_affine(const Eigen::Matrix3d& per_count, const Eigen::Vector3d& offset, int frac);
std::string affine_init(const rt::q31::q_affine& m);
static_assert(in_order({offsetof(rt::q31::q_affine, a), offsetof(rt::q31::q_affine, offset),
                        offsetof(rt::q31::q_affine, shift)}),
              "affine_init writes the fields of q_affine in another order");

}  // namespace gyrocal
