// The C header of a model: the kernel text of its form with the names filled in, its data, the
// interface, the golden vectors and the self-test, under a comment that states provenance, the
// input contract, the fit, the accuracy measured and the cost on the chips.
#include <algorithm>
#include <cctype>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/version.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

// ---------------------------------------------------------------- kernel text

namespace internal {
extern const char* const kKernelSource;  // kernels.inc, compiled in (generated/kernels_text.cpp)
}

const std::string& kernel_source() {
  static const std::string text = internal::kKernelSource;
  return text;
}

namespace {

// The text of one section, from its marker line to the next one.
std::string section_text(const std::string& name) {
  const std::string& src = kernel_source();
  const std::string marker = "/* gyrocal-kernel: " + name + " */";
  const std::size_t at = src.find(marker + "\n");
  if (at == std::string::npos) throw Error("internal: kernels.inc has no section " + name);
  const std::size_t end = src.find("/* gyrocal-kernel: ", at + marker.size());
  return src.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

// Replaces NAME(arg) by replace(arg) throughout text.
template <class F>
std::string replace_calls(const std::string& text, const std::string& name, F replace) {
  std::string out;
  std::size_t pos = 0;
  const std::string open = name + "(";
  while (true) {
    const std::size_t at = text.find(open, pos);
    if (at == std::string::npos) break;
    const std::size_t close = text.find(')', at);
    if (close == std::string::npos) throw Error("internal: an unclosed " + name + " in kernels.inc");
    out.append(text, pos, at - pos);
    out += replace(text.substr(at + open.size(), close - at - open.size()));
    pos = close + 1;
  }
  return out + text.substr(pos);
}

// The prefix of the header's macros and include guard.
std::string upper_case(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return s;
}

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

}  // namespace

std::string kernel_text(const std::string& prefix, Numeric numeric, const std::string& section) {
  std::string text = section_text("common");
  if (numeric == Numeric::q31) {
    text += section_text("fixed") + section_text(section);
  } else {
    text += section_text("real") + section_text(section);
    const bool f = numeric == Numeric::f32;
    text = replace_calls(text, "GR_C", [f](const std::string& v) { return f ? v + "f" : v; });
    text = replace_all(text, "GR_REAL", f ? "float" : "double");
    text = replace_all(text, "GR_EXP_TERMS", std::to_string(f ? rt::f32::exp_terms : rt::f64::exp_terms));
  }
  text = replace_all(text, "GR_OUT_OF_RANGE", upper_case(prefix) + "_FLAG_OUT_OF_RANGE");
  return replace_calls(text, "GR_FN", [&prefix](const std::string& v) { return prefix + "_" + v; });
}

// ---------------------------------------------------------------- the header

namespace {
// A name in a C comment: escaped (no control character, no line of its own), and never its end.
std::string comment_text(const std::string& name) {
  std::string s = printable(name);
  for (std::size_t at = s.find("*/"); at != std::string::npos; at = s.find("*/", at)) s.replace(at, 2, "*\\/");
  return s;
}

// The header's first comment: provenance, the input contract, the fit, the accuracy, the cost.
std::string header_comment(const Model& model, const ExportOptions& o, const CHeader& h) {
  const bool q = o.numeric == Numeric::q31;
  const std::string& p = o.prefix;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  std::string s;
  s += fmt::format("/* {}: gyro compensation by a {} model, {} form.\n",
                   o.header_name.empty() ? p + ".h" : comment_text(o.header_name), model.type(), to_string(o.numeric));
  s += " *\n";
  s += fmt::format(" * Written by gyrocal {} (gyrocal export --format c --numeric {}).\n", kVersion,
                   to_string(o.numeric));
  s += fmt::format(" * Model file: {} (format {}, type {})\n",
                   o.model_name.empty() ? "(not named)" : comment_text(o.model_name), format_tag("model", 1),
                   model.type());
  if (!o.model_sha256.empty()) s += fmt::format(" * SHA-256 of the model file: {}\n", o.model_sha256);
  s += " *\n * Input contract\n";
  if (q) {
    s += fmt::format(" *   raw_counts: int16 counts of the gyro on its own axes x, y, z, at {:g} LSB/(deg/s)\n",
                     o.lsb_per_dps);
    s += " *   rate: int32 in units of 2^-16 deg/s (Q16.16: q31 with a full scale of 32768 deg/s), on the\n"
         " *   calibrated axes x, y, z; rounded to nearest, saturated to +-(2^31 - 1)\n";
  } else {
    s += fmt::format(" *   raw_dps: {} deg/s, the gyro's output on its own axes x, y, z", real);
    s += o.lsb_per_dps > 0 ? fmt::format(" (counts / {:g} LSB/(deg/s))\n", o.lsb_per_dps) : "\n";
    s += fmt::format(" *   rate_dps: {} deg/s on the calibrated axes x, y, z\n", real);
  }
  s += fmt::format(" *   valid raw outputs (deg/s): x {:+.6g} to {:+.6g}, y {:+.6g} to {:+.6g}, z {:+.6g} to {:+.6g}\n",
                   h.range.low_dps[0], h.range.high_dps[0], h.range.low_dps[1], h.range.high_dps[1], h.range.low_dps[2],
                   h.range.high_dps[2]);
  s += fmt::format(" *   ({})\n", h.range.source);
  s += " *   flags returned: bit i (1, 2, 4) when axis i lay in the blind zone and was mapped to 0;\n"
       " *   bit 3 (8) when the input is outside what this form evaluates (the rate is then the linear inverse)\n";
  if (const AccelCorrection* ac = model.accel_correction()) {
    s += " *   accel_mps2: the accelerometer on its own axes, m/s^2";
    s += q ? fmt::format(" (int16 counts at {:g} LSB/g; force out in 2^-16 m/s^2)\n", o.accel_lsb_per_g) : "\n";
    s += fmt::format(" *   {}_accel_compensate gives the specific force on the calibrated axes", p);
    s += ac->has_g_sensitivity
             ? fmt::format("; {}_compensate_with_g removes\n *   the gyro's g-sensitivity with it\n", p)
             : std::string("\n");
  }
  s += " *\n * The fit\n";
  const ExportType& type = export_type_of(model);
  std::vector<std::string> fit = type.fit_lines ? type.fit_lines(model) : std::vector<std::string>{};
  if (fit.empty()) fit.emplace_back("the model file holds no fit statistics");
  for (const std::string& line : fit) s += " *   " + line + "\n";
  s += " *\n * Accuracy against gyrocal's double-precision compensation\n";
  if (q)
    s += fmt::format(" *   tolerance: 1 output LSB (2^-16 deg/s) for the same counts; measured maximum {:.3f} LSB\n",
                     h.accuracy.max_error_lsb);
  else
    s += fmt::format(" *   tolerance: {}; measured maximum {:.3g} deg/s ({:.0f} % of the tolerance at most)\n",
                     tolerance_text(o.numeric), h.accuracy.max_error_dps, 100 * h.accuracy.tolerance_used);
  s += fmt::format(" *   over {} inputs: the {} golden vectors and uniform draws from the valid range\n",
                   h.accuracy.inputs, h.golden_vectors);
  if (h.accuracy.flag_differences > 0)
    s += fmt::format(" *   flags differ from gyrocal's on {} of them (at the edge of a blind band)\n",
                     h.accuracy.flag_differences);
  if (type.accuracy_notes)
    for (const std::string& line : type.accuracy_notes(o.numeric)) s += " *   " + line + "\n";
  s += fmt::format(" *   self-test: {}_self_test() returns the number of golden vectors outside the tolerance\n", p);
  s += fmt::format(" *   the tolerances of the three forms: f64 {}, f32 {} over the valid range, q31 {}\n",
                   tolerance_text(Numeric::f64), tolerance_text(Numeric::f32), tolerance_text(Numeric::q31));
  s += " *\n * Cost, measured by gyrocal's firmware test for the demo's model of this type (QEMU, instructions\n"
       " * executed per sample; arm-none-eabi-gcc 12.2 -O2; no static RAM; this header's model data: ";
  s += fmt::format("{} bytes)\n", h.data_bytes);
  for (const ChipCost& c : chip_costs(model.type(), o.numeric))
    s += fmt::format(" *   {}: {} bytes of code, {} of data, {} of stack at most, {} instructions per sample\n", c.chip,
                     c.code_bytes, c.data_bytes, c.stack_bytes, c.instructions_per_sample);
  s += " *\n * C99, no heap, no recursion, no variable-length arrays, only <stdint.h>. Compiles as C++.\n */\n";
  return s;
}

// The interface: one sample and a block of samples.
std::string interface_text(const ExportOptions& o, const std::string& fn) {
  const std::string& p = o.prefix;
  if (o.numeric == Numeric::q31)
    return fmt::format(
        "/* The compensated rate of one sample; returns its flags. rate may not overlap raw_counts. */\n"
        "static inline unsigned {0}_compensate_q(const int16_t raw_counts[3], int32_t rate[3]) {{\n"
        "  return {1}(&{0}_model, raw_counts, rate);\n}}\n\n"
        "/* n samples interleaved x, y, z (a FIFO block); flags[k] gets sample k's flags unless flags is 0.\n"
        " * Returns the flags of all samples or-ed. */\n"
        "static inline unsigned {0}_compensate_q_block(const int16_t* raw_counts, int32_t* rate, uint32_t n, uint8_t* "
        "flags) {{\n"
        "  unsigned all = 0u;\n  uint32_t k;\n"
        "  for (k = 0; k < n; ++k) {{\n"
        "    const unsigned f = {1}(&{0}_model, raw_counts + 3u * k, rate + 3u * k);\n"
        "    if (flags) flags[k] = (uint8_t)f;\n    all |= f;\n  }}\n  return all;\n}}\n\n",
        p, fn);
  return fmt::format(
      "/* The compensated rate of one sample; returns its flags. rate_dps may be raw_dps. */\n"
      "static inline unsigned {0}_compensate(const {2} raw_dps[3], {2} rate_dps[3]) {{\n"
      "  return {1}(&{0}_model, raw_dps, rate_dps);\n}}\n\n"
      "/* n samples interleaved x, y, z (a FIFO block); flags[k] gets sample k's flags unless flags is 0.\n"
      " * Returns the flags of all samples or-ed. rate_dps may be raw_dps. */\n"
      "static inline unsigned {0}_compensate_block(const {2}* raw_dps, {2}* rate_dps, uint32_t n, uint8_t* flags) "
      "{{\n"
      "  unsigned all = 0u;\n  uint32_t k;\n"
      "  for (k = 0; k < n; ++k) {{\n"
      "    const unsigned f = {1}(&{0}_model, raw_dps + 3u * k, rate_dps + 3u * k);\n"
      "    if (flags) flags[k] = (uint8_t)f;\n    all |= f;\n  }}\n  return all;\n}}\n\n",
      p, fn, o.numeric == Numeric::f64 ? "double" : "float");
}

// The golden vectors and the self-test over them.
std::string self_test_text(const ExportOptions& o, const std::string& P, const Goldens& g, bool has_accel) {
  const std::string& p = o.prefix;
  const bool q = o.numeric == Numeric::q31;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  std::string s =
      fmt::format("/* ---- the self-test: {} golden vectors computed by gyrocal in double ---- */\n\n", g.n);
  if (q) {
    s += fmt::format("static const int16_t {}_golden_counts[{}][3] = {{\n{}}};\n", p, g.n, g.raw_list);
    s += fmt::format("static const int64_t {}_golden_rate[{}][3] = {{\n{}}};\n", p, g.n, g.rate_list);
  } else {
    s += fmt::format("static const {} {}_golden_raw_dps[{}][3] = {{\n{}}};\n", real, p, g.n, g.raw_list);
    s += fmt::format("static const {} {}_golden_rate_dps[{}][3] = {{\n{}}};\n", real, p, g.n, g.rate_list);
  }
  s += fmt::format("static const uint8_t {}_golden_flags[{}] = {{{}}};\n\n", p, g.n, g.flag_list);
  s += fmt::format(
      "/* The number of golden vectors whose rate or flags miss the tolerance: 0 when the header works. */\n"
      "static inline int {}_self_test(void) {{\n  int failures = 0;\n  unsigned k, i;\n"
      "  for (k = 0; k < {}u; ++k) {{\n",
      p, g.n);
  if (q)
    s += fmt::format(
        "    int32_t rate[3];\n    int bad = {0}_compensate_q({0}_golden_counts[k], rate) != {0}_golden_flags[k];\n"
        "    for (i = 0; i < 3u; ++i) {{\n"
        "      const int64_t d = (int64_t)rate[i] - {0}_golden_rate[k][i];\n"
        "      if (d > 1 || d < -1) bad = 1;\n    }}\n",
        p);
  else
    s += fmt::format(
        "    {1} rate[3];\n    int bad = {0}_compensate({0}_golden_raw_dps[k], rate) != {0}_golden_flags[k];\n"
        "    for (i = 0; i < 3u; ++i) {{\n"
        "      const {1} g = {0}_golden_rate_dps[k][i];\n"
        "      const {1} d = rate[i] - g;\n"
        "      const {1} limit = {2}_TOLERANCE_DPS + {2}_TOLERANCE_PER_DPS * (g < 0 ? -g : g);\n"
        "      if (!(d <= limit && d >= -limit)) bad = 1;\n    }}\n",
        p, real, P);
  s += "    failures += bad;\n  }\n";
  if (has_accel) s += fmt::format("  failures += {}_accel_self_test();\n", p);
  s += "  return failures;\n}\n\n";
  return s;
}

}  // namespace

CHeader export_c_header(const Model& model, const ExportOptions& o) {
  o.validate();
  check_c_prefix(o.prefix);
  const std::unique_ptr<Compensator> form = make_compensator(model, o);
  CHeader h;
  h.range = export_range(model, o);
  const std::vector<Eigen::Vector3d> golden = golden_inputs(model, h.range);
  h.accuracy = measure(model, *form, o, h.range, golden);
  h.golden_vectors = golden.size();
  h.data_bytes = form->data_bytes();
  const bool q = o.numeric == Numeric::q31;
  if (h.accuracy.inputs == 0) throw Error("the model gives no finite rate anywhere in its range");
  if (!(h.accuracy.tolerance_used <= 1)) {
    const double error = q ? h.accuracy.max_error_lsb : h.accuracy.max_error_dps;
    const std::string at = vec3(h.accuracy.worst_raw_dps);
    throw Error(fmt::format("the {} form of this {} model {}{}", to_string(o.numeric), model.type(),
                            std::isfinite(error)
                                ? fmt::format("differs from the library by {:.3g} {} at raw {} deg/s, above its "
                                              "tolerance of {}",
                                              error, q ? "output LSB" : "deg/s", at, tolerance_text(o.numeric))
                                : fmt::format("gives no finite rate at raw {} deg/s, where the library gives one", at),
                            o.numeric == Numeric::f64 ? "" : ": use --numeric f64"));
  }
  const Goldens goldens = golden_vectors(model, *form, o, golden);

  const std::string& p = o.prefix;
  const std::string P = upper_case(p);
  std::string s = header_comment(model, o, h);
  s += fmt::format("#ifndef {0}_H\n#define {0}_H\n\n#include <stdint.h>\n\n", P);
  s += fmt::format("#define {}_FLAG_OUT_OF_RANGE {}u\n", P, rt::kOutOfRange);
  if (q) {
    s += fmt::format("#define {}_RATE_FRACTION_BITS 16 /* rate_dps = rate / 65536.0 */\n", P);
    s += fmt::format("#define {}_LSB_PER_DPS {}\n", P, c_double(o.lsb_per_dps));
  } else if (o.numeric == Numeric::f32) {
    // in the header's own type, so that float code stays in float
    s += fmt::format("#define {}_TOLERANCE_DPS {}\n", P, c_float(static_cast<float>(kF32ToleranceDps)));
    s += fmt::format("#define {}_TOLERANCE_PER_DPS {} /* of the rate: tolerance = TOLERANCE_DPS + this |rate| */\n", P,
                     c_float(static_cast<float>(kF32RelativeTolerance)));
  } else {
    s += fmt::format("#define {}_TOLERANCE_DPS {}\n", P, c_double(kF64ToleranceDps));
    s += fmt::format("#define {}_TOLERANCE_PER_DPS 0.0 /* f64: the tolerance does not grow with the rate */\n", P);
  }
  s += "\n/* ---- the kernel (gyrocal's runtime, kernels.inc) ---- */\n\n";
  s += kernel_text(p, o.numeric, form->kernel());
  s += "\n/* ---- the model ---- */\n\n";
  s += form->c_definitions(p);
  s += "\n/* ---- the interface ---- */\n\n";
  s += interface_text(o, p + "_" + form->kernel());
  const ExportType& type = export_type_of(model);
  const std::string parts = type.more_parts ? type.more_parts(model, o, P) : std::string();
  const bool has_accel = model.accel_correction() != nullptr;
  if (has_accel && parts.empty()) throw Error("internal: the " + model.type() + " export holds no accelerometer part");
  s += parts;
  s += self_test_text(o, P, goldens, has_accel);
  s += fmt::format("#endif /* {}_H */\n", P);
  h.text = std::move(s);
  return h;
}
}  // namespace gyrocal
