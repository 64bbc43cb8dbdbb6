// The building blocks of the numeric forms that are not templates (forms.hpp).
#include "forms.hpp"

#include <Eigen/LU>

namespace gyrocal {

std::string c_double(double v) {
  if (!std::isfinite(v)) throw Error("a model number is not finite and cannot be exported");
  std::string s = fmt::format("{:.17g}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

std::string c_float(float v) {
  if (!std::isfinite(v)) throw Error("a model number does not fit in a float and cannot be exported as f32");
  std::string s = fmt::format("{:.9g}", v);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

std::string c_i64(std::int64_t v) {
  if (v == std::numeric_limits<std::int64_t>::min()) return "INT64_MIN";
  return fmt::format("INT64_C({})", v);
}

std::string c_i32(std::int32_t v) {
  return v == std::numeric_limits<std::int32_t>::min() ? "INT32_MIN" : std::to_string(v);
}

std::string i64s(const std::int64_t* v, std::size_t n) { return c_list(v, n, c_i64); }
std::string i32s(const std::int32_t* v, std::size_t n) { return c_list(v, n, c_i32); }
std::string uints(const unsigned* v, std::size_t n) {
  return c_list(v, n, [](unsigned x) { return std::to_string(x) + "u"; });
}

std::string model_init(const std::string& prefix, const std::string& type, const std::string& init) {
  return fmt::format("static const {0}_{1} {0}_model = {2};\n", prefix, type, init);
}

Eigen::Matrix3d inverse(const Eigen::Matrix3d& m) { return m.fullPivLu().inverse(); }

std::int64_t round_to_i64(double v, const std::string& what) {
  if (!(std::abs(v) < 9.2e18)) throw Error(fmt::format("{} does not fit in 64 bits of fixed point", what));
  return static_cast<std::int64_t>(std::llround(v));
}

std::int32_t round_to_i32(double v, const std::string& what) {
  if (!(std::abs(v) < 2147483647.0)) throw Error(fmt::format("{} does not fit in 32 bits of fixed point", what));
  return static_cast<std::int32_t>(std::lround(v));
}

rt::q31::q_affine make_affine(const Eigen::Matrix3d& per_count, const Eigen::Vector3d& offset, int frac) {
  rt::q31::q_affine m{};
  const double largest = std::max(per_count.cwiseAbs().maxCoeff(), 1e-300);
  int shift = static_cast<int>(std::floor(std::log2(std::ldexp(1.0, 30) / (largest * std::ldexp(1.0, frac)))));
  shift = std::clamp(shift, 1, 40);
  while (shift > 1 && std::abs(offset.cwiseAbs().maxCoeff()) * std::ldexp(1.0, frac + shift) > 4e18) --shift;
  m.shift = static_cast<unsigned>(shift);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c)
      m.a[3 * r + c] = round_to_i32(std::ldexp(per_count(r, c), frac + shift), "a scale-factor coefficient");
    m.offset[r] = round_to_i64(std::ldexp(offset[r], frac + shift), "a bias");
  }
  return m;
}

std::string affine_init(const rt::q31::q_affine& m) {
  return fmt::format("{{{}, {}, {}u}}", i32s(m.a, 9), i64s(m.offset, 3), m.shift);
}

}  // namespace gyrocal
