// The host side of the firmware tests. Writes a block of test inputs for a model as a C header,
// and checks what the emulated chip printed for them against the library's compensation, within
// the tolerance of the numeric form (and against the host's runtime, which should agree).
//
//   firmware_check inputs MODEL.json f32|f64|q31 LSB_PER_DPS COUNT OUT.h
//   firmware_check check  MODEL.json f32|f64|q31 LSB_PER_DPS COUNT CHIP_OUTPUT.txt
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/thermal.hpp"

namespace {

using gyrocal::Numeric;

// The model a header compensates with: a thermal model's base (an identity when it has none).
const gyrocal::Model& header_model(const gyrocal::Model& model) {
  static const gyrocal::LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  if (model.thermal_correction() == nullptr) return model;
  const gyrocal::Model* base = dynamic_cast<const gyrocal::ThermalModel&>(model).base();
  return base != nullptr ? *base : identity;
}

struct TestInput {
  Eigen::Vector3d raw;
  double temp_c = 0;  // a thermal model's: from 5 C below its range to 5 C above
};

std::vector<TestInput> test_inputs(const gyrocal::Model& model, const gyrocal::ExportOptions& o, std::size_t n) {
  const gyrocal::ExportRange range = gyrocal::export_range(header_model(model), o);
  const gyrocal::ThermalCorrection* tc = model.thermal_correction();
  gyrocal::Rng rng(7, gyrocal::Stream::user);
  std::vector<TestInput> v;
  for (std::size_t k = 0; k < n; ++k) {
    TestInput x;
    for (int i = 0; i < 3; ++i) x.raw[i] = range.low_dps[i] + (range.high_dps[i] - range.low_dps[i]) * rng.uniform();
    if (tc != nullptr) x.temp_c = tc->tmin_c - 5 + (tc->tmax_c - tc->tmin_c + 10) * rng.uniform();
    v.push_back(x);
  }
  return v;
}

std::int32_t temp_q16(double temp_c) { return static_cast<std::int32_t>(std::lround(std::ldexp(temp_c, 16))); }

int write_inputs(const gyrocal::Model& model,
                 const std::vector<TestInput>& inputs,
                 const gyrocal::ExportOptions& o,
                 const char* path) {
  std::string s = fmt::format("#define TEST_INPUTS {}u\n", inputs.size());
  const char* type = o.numeric == Numeric::q31 ? "int16_t" : o.numeric == Numeric::f64 ? "double" : "float";
  if (model.thermal_correction() != nullptr) {
    // q31: the temperature in 2^-16 deg C
    s += fmt::format("#define TEST_THERMAL 1\nstatic const {} test_temps_c[{}] = {{",
                     o.numeric == Numeric::q31 ? "int32_t" : type, inputs.size());
    for (std::size_t k = 0; k < inputs.size(); ++k)
      s += (k ? ", " : "") + (o.numeric == Numeric::q31   ? std::to_string(temp_q16(inputs[k].temp_c))
                              : o.numeric == Numeric::f32 ? fmt::format("{:.9g}f", static_cast<float>(inputs[k].temp_c))
                                                          : fmt::format("{:.17g}", inputs[k].temp_c));
    s += "};\n";
  }
  s += fmt::format("static const {} test_inputs[{}][3] = {{\n", type, inputs.size());
  for (const TestInput& input : inputs) {
    const Eigen::Vector3d& x = input.raw;
    s += "  {";
    for (int i = 0; i < 3; ++i) {
      if (o.numeric == Numeric::q31)
        s += std::to_string(gyrocal::to_counts(x[i], o.lsb_per_dps));
      else if (o.numeric == Numeric::f32)
        s += fmt::format("{:.9g}f", static_cast<float>(x[i]));
      else
        s += fmt::format("{:.17g}", x[i]);
      s += i < 2 ? ", " : "},\n";
    }
  }
  s += "};\n";
  std::ofstream(path) << s;
  return 0;
}

// name: the model file's name without .json, which tells apart two models of one type.
int check(const gyrocal::Model& whole,
          const std::string& name,
          const std::vector<TestInput>& inputs,
          const gyrocal::ExportOptions& o,
          const char* path) {
  const gyrocal::Model& model = header_model(whole);
  const gyrocal::ThermalCorrection* tc = whole.thermal_correction();
  std::ifstream in(path);
  std::string word;
  unsigned self_test = 1;
  if (!(in >> word) || word != "self-test" || !(in >> std::hex >> self_test)) {
    std::fprintf(stderr, "%s: no self-test line\n", path);
    return 1;
  }
  const auto form = gyrocal::make_compensator(model, o);  // the header's model
  std::unique_ptr<gyrocal::ThermalHeader> thermal;
  if (tc != nullptr) thermal = std::make_unique<gyrocal::ThermalHeader>(whole, o);
  double worst = 0, worst_host = 0;
  std::size_t flag_errors = 0, lines = 0;
  for (const TestInput& input : inputs) {
    const Eigen::Vector3d& raw = input.raw;
    double chip[3];
    for (int i = 0; i < 3; ++i) {
      if (o.numeric == Numeric::f64) {
        std::uint32_t hi = 0, lo = 0;
        in >> std::hex >> hi >> lo;
        const std::uint64_t bits = std::uint64_t{hi} << 32 | lo;
        std::memcpy(&chip[i], &bits, sizeof(double));
      } else {
        std::uint32_t w = 0;
        in >> std::hex >> w;
        if (o.numeric == Numeric::f32) {
          float f;
          std::memcpy(&f, &w, sizeof f);
          chip[i] = f;
        } else {
          chip[i] = static_cast<std::int32_t>(w);
        }
      }
    }
    unsigned flags = 0;
    if (!(in >> std::hex >> flags)) {
      std::fprintf(stderr, "%s: output ends after %zu of %zu inputs\n", path, lines, inputs.size());
      return 1;
    }
    ++lines;
    // The library at the input the chip saw (less a thermal model's offset at the temperature it
    // saw); the host runtime on the same input.
    Eigen::Vector3d seen = raw;
    const double temp_seen = o.numeric == Numeric::f32   ? static_cast<float>(input.temp_c)
                             : o.numeric == Numeric::q31 ? std::ldexp(temp_q16(input.temp_c), -16)
                                                         : input.temp_c;
    double host[3];
    unsigned host_flags = 0;
    if (o.numeric == Numeric::q31) {
      std::int16_t c[3];
      std::int32_t q[3];
      for (int i = 0; i < 3; ++i) c[i] = gyrocal::to_counts(raw[i], o.lsb_per_dps), seen[i] = c[i] / o.lsb_per_dps;
      host_flags = thermal ? thermal->evaluate_q(c, temp_q16(input.temp_c), q) : form->evaluate_q(c, q);
      for (int i = 0; i < 3; ++i) host[i] = q[i];
    } else {
      if (o.numeric == Numeric::f32)
        for (int i = 0; i < 3; ++i) seen[i] = static_cast<float>(raw[i]);
      const double x[3] = {seen[0], seen[1], seen[2]};
      host_flags = thermal ? thermal->evaluate(x, temp_seen, host) : form->evaluate(x, host);
    }
    // A thermal model: the whole model's rate at the temperature, the base's flags there (none
    // with a scale part).
    const Eigen::Vector3d at_base = tc != nullptr ? Eigen::Vector3d(seen - tc->offset_dps(temp_seen)) : seen;
    const Eigen::Vector3d lib =
        tc != nullptr ? gyrocal::rate_at_temperature_dps(whole, seen, temp_seen) : model.rate_dps(seen);
    const unsigned lib_flags =
        model.reports_blind() && (tc == nullptr || !tc->has_scale()) ? model.blind_axes(at_base) : 0u;
    flag_errors += flags != lib_flags || flags != host_flags;
    for (int i = 0; i < 3; ++i) {
      const double reference = o.numeric == Numeric::q31 ? std::ldexp(lib[i], 16) : lib[i];
      worst = std::max(worst, std::abs(chip[i] - reference) /
                                  (o.numeric == Numeric::q31 ? 1.0 : gyrocal::tolerance_dps(o.numeric, reference)));
      worst_host = std::max(worst_host, std::abs(chip[i] - host[i]));
    }
  }
  const char* unit = o.numeric == Numeric::q31 ? "LSB" : "deg/s";
  std::printf(
      "%s %s: self-test %u failures; %zu outputs, max |chip - library| %.3g of the tolerance (%s), max |chip - host "
      "runtime| %.3g %s, %zu flag differences\n",
      name.c_str(), gyrocal::to_string(o.numeric).c_str(), self_test, lines, worst,
      gyrocal::tolerance_text(o.numeric).c_str(), worst_host, unit, flag_errors);
  return self_test == 0 && worst <= 1.0 && flag_errors == 0 && lines == inputs.size() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: firmware_check inputs|check MODEL NUMERIC LSB_PER_DPS COUNT FILE\n");
    return 2;
  }
  try {
    const auto model = gyrocal::load_model(argv[2]);
    gyrocal::ExportOptions o;
    o.numeric = gyrocal::parse_numeric(argv[3]);
    o.lsb_per_dps = std::stod(argv[4]);
    const auto inputs = test_inputs(*model, o, std::stoul(argv[5]));
    if (std::strcmp(argv[1], "inputs") == 0) return write_inputs(*model, inputs, o, argv[6]);
    return check(*model, std::filesystem::path(argv[2]).stem().string(), inputs, o, argv[6]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "firmware_check: %s\n", e.what());
    return 1;
  }
}
