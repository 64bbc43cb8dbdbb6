// The C header of a model: the kernel text of its form with the names filled in, its data, the
// interface, the golden vectors and the self-test, under a comment that states provenance, the
// input contract, the fit, the accuracy measured and the cost on the chips.
#include <algorithm>
#include <cctype>
#include <map>
#include <set>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/version.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/thermal.hpp"

#include "export_internal.hpp"
#include "export_types.hpp"
#include "forms.hpp"

namespace gyrocal {

// ---------------------------------------------------------------- kernel text

namespace internal {
extern const char* const kKernelSource;     // kernels.inc, compiled in (generated/kernels_text.cpp)
extern const char* const kCHeaderTemplate;  // c_header.h.in (generated/c_header_text.cpp)
extern const char* const kCHeaderParts;     // c_header_parts.h.in
}  // namespace internal

const std::string& kernel_source() {
  static const std::string text = internal::kKernelSource;
  return text;
}

namespace {

// The text of one section of src: from its marker line ("/* KIND: NAME */", which it keeps when
// asked) to the next marker of the kind.
std::string section_of(const std::string& src, const char* kind, const std::string& name, bool keep_marker) {
  const std::string marker = fmt::format("/* {}: {} */\n", kind, name);
  const std::size_t at = src.find(marker);
  if (at == std::string::npos) throw Error(fmt::format("internal: no section {} ({})", name, kind));
  const std::size_t from = keep_marker ? at : at + marker.size();
  const std::size_t end = src.find(fmt::format("/* {}: ", kind), at + marker.size());
  return src.substr(from, end == std::string::npos ? std::string::npos : end - from);
}
std::string section_text(const std::string& name) { return section_of(kernel_source(), "gyrocal-kernel", name, true); }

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

std::string kernel_text(const std::string& prefix, Numeric numeric, const std::string& kernel) {
  return kernel_text(prefix, numeric, std::vector<std::string>{kernel});
}

std::string kernel_text(const std::string& prefix, Numeric numeric, const std::vector<std::string>& kernels) {
  std::string text = section_text("common") + section_text(numeric == Numeric::q31 ? "fixed" : "real");
  for (const std::string& k : kernels) text += section_text(k);
  if (numeric != Numeric::q31) {
    const bool f = numeric == Numeric::f32;
    text = replace_calls(text, "GR_C", [f](const std::string& v) { return f ? v + "f" : v; });
    text = replace_all(text, "GR_REAL", f ? "float" : "double");
    text = replace_all(text, "GR_EXP_TERMS", std::to_string(f ? rt::f32::exp_terms : rt::f64::exp_terms));
  }
  text = replace_all(text, "GR_OUT_OF_RANGE", upper_case(prefix) + "_FLAG_OUT_OF_RANGE");
  text = replace_all(text, "GR_NULL", "0");
  return replace_calls(text, "GR_FN", [&prefix](const std::string& v) { return prefix + "_" + v; });
}

// ---------------------------------------------------------------- the template and the parts

std::string render(const std::string& text, const std::map<std::string, std::string>& holes) {
  std::string out;
  std::set<std::string> used;
  std::size_t pos = 0;
  while (true) {
    const std::size_t at = text.find("{{", pos);
    if (at == std::string::npos) break;
    const std::size_t close = text.find("}}", at);
    if (close == std::string::npos) throw Error("internal: an unclosed {{ in the header's template");
    const std::string name = text.substr(at + 2, close - at - 2);
    const auto hole = holes.find(name);
    if (hole == holes.end()) throw Error("internal: the header's template has a hole no value fills: " + name);
    used.insert(name);
    const bool line = (at == 0 || text[at - 1] == '\n') && text.compare(close + 2, 1, "\n") == 0;
    const std::string& value = hole->second;
    if (line && !value.empty() && value.back() != '\n')
      throw Error("internal: the header's line " + name + " does not end its line");
    out.append(text, pos, at - pos);
    out += value;
    pos = close + 2 + (line ? 1 : 0);  // a line hole takes its newline with it
  }
  for (const auto& [name, value] : holes)
    if (!used.count(name)) throw Error("internal: the header's template has no hole " + name);
  return out + text.substr(pos);
}

std::string render_c_header(const std::map<std::string, std::string>& holes) {
  return render(internal::kCHeaderTemplate, holes);
}

std::string c_part(const std::string& section, const CPartNames& names) {
  static const std::string parts = internal::kCHeaderParts;
  std::string text = section_of(parts, "gyrocal-part", section, false);
  const std::string& p = names.prefix;
  text = replace_calls(text, "GR_FN", [&p](const std::string& v) { return p + "_" + v; });
  text = replace_calls(text, "GR_MACRO", [&p](const std::string& v) { return upper_case(p) + "_" + v; });
  text = replace_all(text, "GR_REAL", names.numeric == Numeric::f64 ? "double" : "float");
  if (!names.kernel.empty()) text = replace_all(text, "GR_KERNEL", p + "_" + names.kernel);
  text = replace_all(text, "GR_VECTORS", fmt::format("{}u", names.vectors));
  if (text.find("GR_") != std::string::npos)
    throw Error("internal: a marker left in the header's part " + section + ": " + text.substr(text.find("GR_"), 20));
  return text;
}

// ---------------------------------------------------------------- the header

namespace {
// A name in a C comment: escaped (no control character, no line of its own), and never its end.
std::string comment_text(const std::string& name) {
  std::string s = printable(name);
  for (std::size_t at = s.find("*/"); at != std::string::npos; at = s.find("*/", at)) s.replace(at, 2, "*\\/");
  return s;
}

// The holes of the header's first comment: provenance, the input contract, the fit, the
// accuracy, the cost.
void comment_holes(const Model& model,
                   const ExportOptions& o,
                   const CHeader& h,
                   std::map<std::string, std::string>& m) {
  const bool q = o.numeric == Numeric::q31;
  const std::string& p = o.prefix;
  const char* real = o.numeric == Numeric::f64 ? "double" : "float";
  m["file"] = o.header_name.empty() ? p + ".h" : comment_text(o.header_name);
  m["type"] = model.type();
  m["numeric"] = to_string(o.numeric);
  m["version"] = kVersion;
  m["model_file"] = o.model_name.empty() ? "(not named)" : comment_text(o.model_name);
  m["model_format"] = format_tag("model", 1);
  m["sha256"] = o.model_sha256.empty() ? "" : fmt::format(" * SHA-256 of the model file: {}\n", o.model_sha256);
  std::string& contract = m["contract"];
  if (q) {
    contract += fmt::format(" *   raw_counts: int16 counts of the gyro on its own axes x, y, z, at {:g} LSB/(deg/s)\n",
                            o.lsb_per_dps);
    contract +=
        " *   rate: int32 in units of 2^-16 deg/s (Q16.16: q31 with a full scale of 32768 deg/s), on the\n"
        " *   calibrated axes x, y, z; rounded to nearest, saturated to +-(2^31 - 1)\n";
  } else {
    contract += fmt::format(" *   raw_dps: {} deg/s, the gyro's output on its own axes x, y, z", real);
    contract += o.lsb_per_dps > 0 ? fmt::format(" (counts / {:g} LSB/(deg/s))\n", o.lsb_per_dps) : "\n";
    contract += fmt::format(" *   rate_dps: {} deg/s on the calibrated axes x, y, z\n", real);
  }
  m["range"] = fmt::format("x {:+.6g} to {:+.6g}, y {:+.6g} to {:+.6g}, z {:+.6g} to {:+.6g}", h.range.low_dps[0],
                           h.range.high_dps[0], h.range.low_dps[1], h.range.high_dps[1], h.range.low_dps[2],
                           h.range.high_dps[2]);
  m["range_source"] = h.range.source;
  std::string& accel = m["accel_contract"];
  if (const AccelCorrection* ac = model.accel_correction()) {
    accel += " *   accel_mps2: the accelerometer on its own axes, m/s^2";
    accel += q ? fmt::format(" (int16 counts at {:g} LSB/g; force out in 2^-16 m/s^2)\n", o.accel_lsb_per_g) : "\n";
    accel += fmt::format(" *   {}_accel_compensate gives the specific force on the calibrated axes", p);
    accel += ac->has_g_sensitivity
                 ? fmt::format("; {}_compensate_with_g removes\n *   the gyro's g-sensitivity with it\n", p)
                 : std::string("\n");
  }
  const ExportType& type = export_type_of(model);
  std::vector<std::string> fit = type.fit_lines ? type.fit_lines(model) : std::vector<std::string>{};
  if (fit.empty()) fit.emplace_back("the model file holds no fit statistics");
  for (const std::string& line : fit) m["fit"] += " *   " + line + "\n";
  std::string& accuracy = m["accuracy"];
  if (q)
    accuracy +=
        fmt::format(" *   tolerance: 1 output LSB (2^-16 deg/s) for the same counts; measured maximum {:.3f} LSB\n",
                    h.accuracy.max_error_lsb);
  else
    accuracy += fmt::format(" *   tolerance: {}; measured maximum {:.3g} deg/s ({:.0f} % of the tolerance at most)\n",
                            tolerance_text(o.numeric), h.accuracy.max_error_dps, 100 * h.accuracy.tolerance_used);
  accuracy += fmt::format(" *   over {} inputs: the {} golden vectors and uniform draws from the valid range\n",
                          h.accuracy.inputs, h.golden_vectors);
  if (h.accuracy.flag_differences > 0)
    accuracy += fmt::format(" *   flags differ from gyrocal's on {} of them (at the edge of a blind band)\n",
                            h.accuracy.flag_differences);
  if (type.accuracy_notes)
    for (const std::string& line : type.accuracy_notes(o.numeric)) accuracy += " *   " + line + "\n";
  m["prefix"] = p;
  m["tolerance_f64"] = tolerance_text(Numeric::f64);
  m["tolerance_f32"] = tolerance_text(Numeric::f32);
  m["tolerance_q31"] = tolerance_text(Numeric::q31);
  m["data_bytes"] = std::to_string(h.data_bytes);
  std::string& cost = m["cost"];
  for (const ChipCost& c : chip_costs(model.type(), o.numeric))
    cost += fmt::format(" *   {}: {} bytes of code, {} of data, {} of stack at most, {} instructions per sample\n",
                        c.chip, c.code_bytes, c.data_bytes, c.stack_bytes, c.instructions_per_sample);
}

// The numeric form's constants, after the flag's.
std::string constants_text(const ExportOptions& o, const std::string& P) {
  std::string s;
  if (o.numeric == Numeric::q31) {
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
  return s;
}

// The golden vectors, in the form's own types.
std::string golden_text(const ExportOptions& o, const Goldens& g) {
  const std::string& p = o.prefix;
  std::string s;
  if (o.numeric == Numeric::q31) {
    s += fmt::format("static const int16_t {}_golden_counts[{}][3] = {{\n{}}};\n", p, g.n, g.raw_list);
    s += fmt::format("static const int64_t {}_golden_rate[{}][3] = {{\n{}}};\n", p, g.n, g.rate_list);
  } else {
    const char* real = o.numeric == Numeric::f64 ? "double" : "float";
    s += fmt::format("static const {} {}_golden_raw_dps[{}][3] = {{\n{}}};\n", real, p, g.n, g.raw_list);
    s += fmt::format("static const {} {}_golden_rate_dps[{}][3] = {{\n{}}};\n", real, p, g.n, g.rate_list);
  }
  s += fmt::format("static const uint8_t {}_golden_flags[{}] = {{{}}};\n\n", p, g.n, g.flag_list);
  return s;
}

// The thermal part's lines of the header's first comment: its contract, its fit, its accuracy.
void thermal_holes(const ThermalModel& m,
                   const ExportOptions& o,
                   const CHeader& h,
                   std::map<std::string, std::string>& holes) {
  const ThermalCorrection& c = m.correction();
  const std::string& p = o.prefix;
  const bool q = o.numeric == Numeric::q31;
  holes["type"] = m.base() ? fmt::format("thermal (in front of a {})", m.base()->type()) : std::string("thermal");
  std::string& t = holes["thermal_contract"];
  t +=
      q ? fmt::format(" *   temp: int32 in 2^-16 deg C (Q16.16), the gyro's temperature sensor; {}_compensate_t_q\n", p)
        : fmt::format(" *   temp_c: deg C, the gyro's temperature sensor; {}_compensate_t\n", p);
  t += fmt::format(" *   removes the bias at it (held to {:g}..{:g} C) ", c.tmin_c, c.tmax_c);
  t += c.has_scale() ? "and applies K(T)^-1" : fmt::format("before {}_compensate{}", p, q ? "_q" : "");
  t += c.lag_s > 0
           ? fmt::format(
                 ";\n *   the model takes the temperature through a {:.4g} s lag: pass {}_thermal_lag_update{}'s\n",
                 c.lag_s, p, q ? "_q" : "")
           : std::string("\n");
  std::string& fit = holes["fit"];
  fit += fmt::format(" *   thermal: degree {} about {:g} C over {:g} to {:g} C{}{}\n", c.degree(), c.tref_c, c.tmin_c,
                     c.tmax_c, c.lag_s > 0 ? fmt::format(", lag {:.4g} s", c.lag_s) : "",
                     c.has_scale() ? fmt::format(", K(T) of degree {}", c.scale_coefficients.cols() - 1) : "");
  if (m.fit_record.contains("residual_drift_peak_to_peak_dps") && m.fit_record.contains("raw_drift_peak_to_peak_dps"))
    fit += " *   thermal: the session's bias drift, max - min of 10 s means (deg/s), raw " +
           vec3(JsonObject(m.fit_record, "").vector3("raw_drift_peak_to_peak_dps"), "{:.4f}") + ", compensated " +
           vec3(JsonObject(m.fit_record, "").vector3("residual_drift_peak_to_peak_dps"), "{:.4f}") + "\n";
  holes["accuracy"] +=
      fmt::format(" *   the thermal part: {} more golden vectors from {:g} to {:g} C, measured maximum {:.3g} {}\n",
                  h.thermal_vectors, c.tmin_c - 5, c.tmax_c + 5, h.thermal_max_error, q ? "LSB" : "deg/s");
  std::string costs;
  // data/firmware_costs.csv names a thermal model with a scale part thermal-scale
  for (const ChipCost& k : chip_costs(c.has_scale() ? "thermal-scale" : ThermalModel::kType, o.numeric))
    costs += fmt::format(
        " *   {} with the thermal part (compensate_t{}): {} bytes of code, {} of data, {} of stack at most, "
        "{} instructions per sample\n",
        k.chip, q ? "_q" : "", k.code_bytes, k.data_bytes, k.stack_bytes, k.instructions_per_sample);
  holes["cost"] += costs;
}

}  // namespace

CHeader export_c_header(const Model& whole, const ExportOptions& o) {
  o.validate();
  check_c_prefix(o.prefix);
  // A thermal model: its base (an identity when it stands alone) is the header's model, its curve
  // the thermal part.
  const ThermalCorrection* tc = whole.thermal_correction();
  const auto* thermal = tc != nullptr ? dynamic_cast<const ThermalModel*>(&whole) : nullptr;
  const LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const Model& model = thermal == nullptr ? whole : thermal->base() != nullptr ? *thermal->base() : identity;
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
  std::map<std::string, std::string> holes;
  comment_holes(model, o, h, holes);
  holes["GUARD"] = P;
  holes["out_of_range"] = std::to_string(rt::kOutOfRange);
  holes["constants"] = constants_text(o, P);
  holes["kernel"] = kernel_text(p, o.numeric,
                                thermal != nullptr && q ? std::vector<std::string>{form->kernel(), "q_thermal"}
                                                        : std::vector<std::string>{form->kernel()});
  holes["model"] = form->c_definitions(p);
  const CPartNames names{p, o.numeric, form->kernel(), goldens.n};
  holes["interface"] = c_part(q ? "api-fixed" : "api-real", names);
  const ExportType& type = export_type_of(model);
  const std::string parts = type.more_parts ? type.more_parts(model, o, P) : std::string();
  const bool has_accel = model.accel_correction() != nullptr;
  if (has_accel && parts.empty()) throw Error("internal: the " + model.type() + " export holds no accelerometer part");
  holes["accel_part"] = parts;
  holes["vectors"] = std::to_string(goldens.n);
  holes["golden"] = golden_text(o, goldens);
  holes["thermal_contract"] = "";
  holes["thermal_part"] = "";
  if (thermal != nullptr) {
    const ThermalPart part = thermal_part_text(whole, model, *form, golden, o, P);
    holes["thermal_part"] = part.text;
    h.thermal_vectors = part.vectors;
    h.thermal_max_error = part.max_error;
    thermal_holes(*thermal, o, h, holes);
  }
  holes["self_test"] = c_part(q ? "self-test-fixed" : "self-test-real", names) +
                       (has_accel ? c_part("self-test-with-accel", names) : std::string()) +
                       (thermal != nullptr ? c_part("self-test-with-thermal", names) : std::string()) +
                       c_part("self-test-end", names);
  std::string s = render_c_header(holes);
  h.text = std::move(s);
  return h;
}
}  // namespace gyrocal
