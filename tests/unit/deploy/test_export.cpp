#include <cctype>
#include <cmath>
#include <fmt/format.h>
#include <regex>

#include "gyrocal/core/builtin_data.hpp"
#include "gyrocal/core/csv_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/sha256.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/models/asymmetric.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/models/polynomial.hpp"
#include "gyrocal/models/table.hpp"
#include "gyrocal/models/thermal.hpp"
#include "gyrocal/runtime/runtime.hpp"

#include "deploy/export_internal.hpp"
#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// Every model type fitted to one simulated calibration of the paper's device (its table has a
// blind zone).
struct Models {
  PlateauTable means = test::simulated_means(load_device("paper"), 75, 5);
  std::vector<std::unique_ptr<Model>> all = [this] {
    std::vector<std::unique_ptr<Model>> v;
    v.push_back(std::make_unique<LinearModel>(fit_linear(means)));
    v.push_back(std::make_unique<AsymmetricLinearModel>(fit_linear_asym(means)));
    v.push_back(std::make_unique<PolynomialModel>(fit_poly(means, 5)));
    v.push_back(std::make_unique<TableModel>(fit_table(means)));
    v.push_back(std::move(fit_nn(FitData{means, nullptr, {}}, NnSettings{}).model));
    return v;
  }();
};
const Models& models() {
  static const Models m;
  return m;
}

ExportOptions options(Numeric n) {
  ExportOptions o;
  o.numeric = n;
  o.lsb_per_dps = 131;
  o.test_inputs = 2000;
  return o;
}

// The runtime (the exported header's own code) against the library, on the golden vectors and on
// uniform draws over the model's range: the tolerance of each form, and the same blind flags.
// Every setting is checked before a model is looked at, naming the flag and its unit.
TEST(Export, SettingsOutOfRangeAreUsageErrors) {
  const auto bad = [](auto change, std::initializer_list<std::string> texts) {
    ExportOptions o;
    change(o);
    test::expect_error([&] { o.validate(); }, texts, ErrorKind::usage);
    const LinearModel m(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
    test::expect_error([&] { export_c_header(m, o); }, texts, ErrorKind::usage);
  };
  bad([](ExportOptions& o) { o.lsb_per_dps = -131; }, {"--lsb-per-dps", "LSB/(deg/s)"});
  bad([](ExportOptions& o) { o.accel_lsb_per_g = NAN; }, {"--accel-lsb-per-g", "LSB/g"});
  bad([](ExportOptions& o) { o.range_dps = INFINITY; }, {"--range-dps", "deg/s"});
  bad([](ExportOptions& o) { o.test_inputs = 0; }, {"test inputs"});
  EXPECT_NO_THROW(ExportOptions{}.validate());
}

TEST(Export, EveryModelTypeInEveryFormMatchesTheLibraryWithinItsTolerance) {
  for (const auto& model : models().all)
    for (Numeric n : {Numeric::f64, Numeric::f32, Numeric::q31}) {
      const ExportOptions o = options(n);
      const auto form = make_compensator(*model, o);
      const ExportRange range = export_range(*model, o);
      std::vector<Eigen::Vector3d> inputs = golden_inputs(*model, range);
      ASSERT_GE(inputs.size(), 32u);
      Rng rng(3, Stream::user);
      for (int k = 0; k < 2000; ++k) {
        Eigen::Vector3d x;
        for (int i = 0; i < 3; ++i) x[i] = range.low_dps[i] + (range.high_dps[i] - range.low_dps[i]) * rng.uniform();
        inputs.push_back(x);
      }
      double worst = 0;
      for (const Eigen::Vector3d& raw : inputs) {
        Eigen::Vector3d seen = raw, out;
        unsigned flags = 0;
        if (n == Numeric::q31) {
          std::int16_t c[3];
          std::int32_t q[3];
          for (int i = 0; i < 3; ++i) c[i] = to_counts(raw[i], o.lsb_per_dps), seen[i] = c[i] / o.lsb_per_dps;
          flags = form->evaluate_q(c, q);
          for (int i = 0; i < 3; ++i) out[i] = q[i] / 65536.0;
        } else {
          if (n == Numeric::f32)
            for (int i = 0; i < 3; ++i) seen[i] = static_cast<float>(raw[i]);
          double r[3];
          const double x[3] = {seen[0], seen[1], seen[2]};
          flags = form->evaluate(x, r);
          out = {r[0], r[1], r[2]};
        }
        const Eigen::Vector3d lib = model->rate_dps(seen);
        ASSERT_TRUE(lib.allFinite());
        for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(out[i] - lib[i]) / tolerance_dps(n, lib[i]));
        EXPECT_EQ(flags, model->reports_blind() ? model->blind_axes(seen) : 0u)
            << model->type() << " " << to_string(n) << " at " << raw.transpose();
      }
      EXPECT_LE(worst, 1.0) << model->type() << " " << to_string(n) << ": the largest share of the tolerance";
      // Not vacuous: f32 and q31 do differ from the library, by rounding.
      if (n != Numeric::f64) {
        EXPECT_GT(worst, 0.0) << model->type() << " " << to_string(n);
      }
    }
}

TEST(Export, GoldenVectorsCoverTheBlindZone) {
  const Model& table = *models().all[3];
  ASSERT_EQ(table.type(), "table");
  ASSERT_TRUE(table.reports_blind());
  const auto v = golden_inputs(table, export_range(table, options(Numeric::f32)));
  unsigned blind = 0;
  for (const Eigen::Vector3d& x : v) blind |= table.blind_axes(x);
  EXPECT_EQ(blind, 7u);  // every axis' blind band has a vector in it
}

// C tokens of a text: identifiers and numbers whole, every other character alone; comments and
// blanks dropped.
std::vector<std::string> c_tokens(const std::string& text) {
  std::vector<std::string> tokens;
  std::size_t i = 0;
  const auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.'; };
  while (i < text.size()) {
    if (text.compare(i, 2, "/*") == 0) {
      i = text.find("*/", i + 2) + 2;
    } else if (std::isspace(static_cast<unsigned char>(text[i]))) {
      ++i;
    } else if (word(text[i])) {
      std::size_t j = i;
      while (j < text.size() && word(text[j])) ++j;
      tokens.push_back(text.substr(i, j - i));
      i = j;
    } else {
      tokens.emplace_back(1, text[i++]);
    }
  }
  return tokens;
}

// The tokens of kernels.inc's sections with its markers expanded as the C preprocessor expands
// the runtime's macros: GR_FN(x) -> p_x, GR_C(v) -> v (with f for float), GR_REAL, GR_EXP_TERMS,
// GR_OUT_OF_RANGE and GR_NULL by their values. An independent reading of what kernel_text writes.
std::vector<std::string> expanded(const std::vector<std::string>& in, Numeric n) {
  const bool f32 = n == Numeric::f32;
  std::vector<std::string> out;
  for (std::size_t k = 0; k < in.size(); ++k) {
    const std::string& t = in[k];
    if ((t == "GR_FN" || t == "GR_C") && k + 1 < in.size() && in[k + 1] == "(") {
      std::size_t close = k + 2;  // the matching parenthesis
      for (int depth = 1; depth > 0; ++close) depth += in[close] == "(" ? 1 : in[close] == ")" ? -1 : 0;
      std::vector<std::string> arg(in.begin() + static_cast<long>(k) + 2, in.begin() + static_cast<long>(close) - 1);
      if (t == "GR_FN") {
        out.push_back("p_" + arg.at(0));
      } else {
        if (f32) arg.back() += "f";
        out.insert(out.end(), arg.begin(), arg.end());
      }
      k = close - 1;
    } else if (t == "GR_REAL") {
      out.emplace_back(f32 ? "float" : "double");
    } else if (t == "GR_EXP_TERMS") {
      out.push_back(std::to_string(f32 ? runtime::f32::exp_terms : runtime::f64::exp_terms));
    } else if (t == "GR_OUT_OF_RANGE") {
      out.emplace_back("P_FLAG_OUT_OF_RANGE");
    } else if (t == "GR_NULL") {
      out.emplace_back("0");
    } else {
      out.push_back(t);
    }
  }
  return out;
}

std::string source_section(const std::string& name) {
  const std::string& src = kernel_source();
  const std::size_t at = src.find("/* gyrocal-kernel: " + name + " */\n");
  EXPECT_NE(at, std::string::npos) << name;
  const std::size_t end = src.find("/* gyrocal-kernel: ", at + 1);
  return src.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

TEST(Export, KernelTextIsTheKernelsWithTheirMarkersExpanded) {
  for (const auto& m : models().all)
    for (Numeric n : {Numeric::f32, Numeric::f64, Numeric::q31}) {
      ExportOptions o = options(n);
      const std::string kernel = make_compensator(*m, o)->kernel();
      const std::string base = n == Numeric::q31 ? "fixed" : "real";
      const std::vector<std::string> want =
          expanded(c_tokens(source_section("common") + source_section(base) + source_section(kernel)), n);
      const std::vector<std::string> got = c_tokens(kernel_text("p", n, kernel));
      EXPECT_EQ(got, want) << m->type() << " " << to_string(n);
      EXPECT_GT(got.size(), 100u);
    }
}

// The kernels' own tanh: the errors the headers state.
TEST(Export, TheKernelsTanhMeetsItsStatedError) {
  double e64 = 0, e32 = 0, eq = 0;
  for (double x = -25; x <= 25; x += 1.0 / 4096) {
    const long double exact = std::tanh(static_cast<long double>(x));
    e64 = std::max(e64, static_cast<double>(std::abs(runtime::f64::tanh(x) - exact)));
    const float xf = static_cast<float>(x);
    e32 =
        std::max(e32, static_cast<double>(std::abs(runtime::f32::tanh(xf) - std::tanh(static_cast<long double>(xf)))));
    const auto z = static_cast<std::int64_t>(std::llround(std::ldexp(x, 32)));
    const long double exact_q = std::tanh(std::ldexp(static_cast<long double>(z), -32));
    eq = std::max(eq, static_cast<double>(
                          std::abs(std::ldexp(static_cast<long double>(runtime::q31::q_tanh(z)), -31) - exact_q)));
  }
  EXPECT_LE(e64, kTanhMaxErrorF64);
  EXPECT_LE(e32, kTanhMaxErrorF32);
  EXPECT_LE(eq, kTanhMaxErrorQ31);
  EXPECT_GT(e32, 0.0);
}

// Every q31 kernel's _less form: counts less a whole number of counts, n 2^16 in 2^-16 counts, is
// the kernel at the counts less n (the same integer sums), and less a fraction of a count lies
// between its neighbours' rates within an LSB.
TEST(Export, EveryFixedPointKernelTakesCountsLessAnOffset) {
  Rng rng(3, Stream::user);
  for (const auto& m : models().all) {
    const auto form = make_compensator(*m, options(Numeric::q31));
    int checked = 0;
    for (int k = 0; k < 300; ++k) {
      std::int16_t c[3], shifted[3];
      std::int64_t less[3];
      for (int i = 0; i < 3; ++i) {
        const auto n = static_cast<int>(std::lround(40 * rng.uniform() - 20));
        c[i] = static_cast<std::int16_t>(std::lround(2000 * rng.uniform() - 1000));
        shifted[i] = static_cast<std::int16_t>(c[i] - n);
        less[i] = std::int64_t{n} * 65536;
      }
      std::int32_t a[3], b[3];
      const unsigned fa = form->evaluate_q_less(c, less, a), fb = form->evaluate_q(shifted, b);
      EXPECT_EQ(fa, fb) << m->type();
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i], b[i], m->type() == "nn" ? 1 : 0) << m->type() << " " << k;
      ++checked;
    }
    EXPECT_EQ(checked, 300);
  }
}

// The fixed-point lag against the library's lag_step in double, for steps from far below 1/16 of
// the lag (its series alone) to beyond it (the series of a halved step, squared).
TEST(Export, TheFixedPointLagFollowsTheLibrarysLag) {
  for (const double lag_s : {0.05, 0.5, 3.0, 90.0, 3600.0})
    for (const double dt_s : {0.001, 0.01, 0.1, 1.0}) {
      runtime::q31::q_thermal_model m{};
      m.lag_us = std::llround(lag_s * 1e6);
      runtime::q31::q_thermal_lag s{};
      const auto q16 = [](double c) { return static_cast<std::int32_t>(std::lround(c * 65536)); };
      runtime::q31::q_thermal_lag_start(&m, &s, q16(-20), static_cast<std::uint32_t>(std::lround(dt_s * 1e6)));
      const double step = lag_step(dt_s, lag_s);
      double lagged = -20, worst = 0;
      for (int k = 0; k < 2000; ++k) {
        const double to = k < 1000 ? 70 : 10;
        lagged += step * (to - lagged);
        const std::int32_t got = runtime::q31::q_thermal_lag_update(&s, q16(to));
        worst = std::max(worst, std::abs(got / 65536.0 - lagged));
      }
      EXPECT_LE(worst, 3.0 / 65536) << lag_s << " s lag, " << dt_s << " s steps";
    }
}

// A thermal cubic in front of every model type, and alone: what the header computes on this host
// (ThermalHeader, the kernels the header carries) against the library at the temperature, in
// every form, over the raw range and from 10 C below the range to 10 C above it.
TEST(Export, ThermalHeadersMatchTheLibraryInEveryFormInFrontOfEveryType) {
  ThermalCorrection c;
  c.tref_c = 25;
  c.tmin_c = -10;
  c.tmax_c = 60;
  c.coefficients_dps.resize(3, 4);
  c.coefficients_dps << 0.8, 0.021, -3e-4, 2e-6, -1.1, -0.015, 1e-4, -1e-6, 0.3, 0.009, 2e-4, 3e-6;
  c.standard_errors_dps = Eigen::MatrixXd::Zero(3, 4);
  std::vector<std::unique_ptr<Model>> thermal;
  thermal.push_back(std::make_unique<ThermalModel>(c, nullptr));
  for (const auto& m : models().all) {
    ThermalCorrection with_base = c;
    with_base.zero_dps = zero_rate_raw_dps(*m);
    thermal.push_back(std::make_unique<ThermalModel>(with_base, model_from_json(m->to_json(), "test")));
  }
  Rng rng(5, Stream::user);
  for (const auto& t : thermal) {
    const auto& tm = dynamic_cast<const ThermalModel&>(*t);
    const std::string base = tm.base() != nullptr ? tm.base()->type() : "none";
    for (Numeric n : {Numeric::f32, Numeric::f64, Numeric::q31}) {
      const ThermalHeader header(*t, options(n));
      const ExportRange range = export_range(header.base(), options(n));
      double worst = 0;
      for (int k = 0; k < 400; ++k) {
        Eigen::Vector3d raw = 0.5 * (range.low_dps + range.high_dps);
        for (int i = 0; i < 3; ++i) raw[i] += 0.6 * (range.high_dps[i] - range.low_dps[i]) * (rng.uniform() - 0.5);
        double temp_c = -20 + 90 * rng.uniform();
        double got[3];
        if (n == Numeric::q31) {
          std::int16_t counts[3];
          for (int i = 0; i < 3; ++i) raw[i] = (counts[i] = to_counts(raw[i], 131)) / 131.0;
          const auto temp = static_cast<std::int32_t>(std::lround(temp_c * 65536));
          temp_c = temp / 65536.0;
          std::int32_t q[3];
          (void)header.evaluate_q(counts, temp, q);
          for (int i = 0; i < 3; ++i) got[i] = q[i] / 65536.0;
        } else {
          if (n == Numeric::f32) {
            for (int i = 0; i < 3; ++i) raw[i] = static_cast<float>(raw[i]);
            temp_c = static_cast<float>(temp_c);
          }
          const double in[3] = {raw[0], raw[1], raw[2]};
          (void)header.evaluate(in, temp_c, got);
        }
        const Eigen::Vector3d want = rate_at_temperature_dps(*t, raw, temp_c);
        for (int i = 0; i < 3; ++i) {
          const double tolerance = n == Numeric::q31 ? 1.0 / 65536 : tolerance_dps(n, want[i]);
          worst = std::max(worst, std::abs(got[i] - want[i]) / tolerance);
        }
      }
      EXPECT_LE(worst, 1.0) << base << " " << to_string(n);
      if (n == Numeric::q31) {
        EXPECT_GT(worst, 0.0) << base;  // the comparison sees rounding
      }
    }
  }
}

TEST(Export, TheHeaderCarriesItsProvenanceKernelAndSelfTest) {
  const Model& nn = *models().all[4];
  ExportOptions o = options(Numeric::f32);
  o.prefix = "imu0";
  o.model_name = "nn.json";
  o.model_sha256 = std::string(64, 'a');
  const CHeader h = export_c_header(nn, o);
  for (const char* part :
       {"gyrocal 0.", "nn.json", "gyrocal.model/1", "SHA-256 of the model file: aaaa", "LSB/(deg/s)",
        "valid raw outputs (deg/s)", "tolerance: 0.0002 deg/s", "static inline unsigned imu0_compensate(",
        "imu0_compensate_block(", "static inline int imu0_self_test(void)", "imu0_tanh(", "#include <stdint.h>"})
    EXPECT_NE(h.text.find(part), std::string::npos) << part;
  EXPECT_EQ(h.text.find("GR_"), std::string::npos);  // every marker of kernels.inc filled in
  const std::size_t code = h.text.find("---- the kernel");
  ASSERT_NE(code, std::string::npos);
  // float code stays in float: no double declared anywhere in the code
  EXPECT_FALSE(std::regex_search(h.text.substr(code), std::regex(R"(\bdouble\s+[A-Za-z_*])"))) << h.text;
  EXPECT_GE(h.golden_vectors, 32u);
  EXPECT_EQ(h.text.find("#include", h.text.find("#include") + 1), std::string::npos);  // one include only
}

// The export registry knows every model type of the model registry: each, fitted with its default
// settings, is exported (f64) and measured.
TEST(Export, TheHeaderTemplateIsFilledWholeOrRefused) {
  // A line hole takes whole lines in place of its line (none when empty); an inline hole its text.
  EXPECT_EQ(render("a {{x}} b\n{{lines}}\nend\n", {{"x", "1"}, {"lines", "l1\nl2\n"}}), "a 1 b\nl1\nl2\nend\n");
  EXPECT_EQ(render("a\n{{lines}}\nend\n", {{"lines", ""}}), "a\nend\n");
  EXPECT_EQ(render("{{x}}{{x}}", {{"x", "{{y}}"}}), "{{y}}{{y}}");  // a value is not read for holes
  test::expect_error([] { render("a {{x}}", {}); }, {"a hole no value fills: x"});
  test::expect_error([] { render("a {{x}}", {{"x", "1"}, {"y", "2"}}); }, {"no hole y"});
  test::expect_error([] { render("a\n{{lines}}\nb", {{"lines", "no newline"}}); }, {"does not end its line"});
  test::expect_error([] { render("a {{x", {{"x", "1"}}); }, {"unclosed"});
  // The template's holes are exactly those export_c_header fills: every form renders.
  const LinearModel linear(Eigen::Vector3d(0.5, -0.2, 0.1), Eigen::Matrix3d::Identity() * 1.01);
  for (const Numeric n : {Numeric::f32, Numeric::f64, Numeric::q31}) {
    ExportOptions o;
    o.numeric = n;
    o.lsb_per_dps = 131;
    const std::string text = export_c_header(linear, o).text;
    EXPECT_FALSE(std::regex_search(text, std::regex("\\{\\{[A-Za-z_0-9]+\\}\\}")));  // no hole left
    EXPECT_EQ(text.find("GR_"), std::string::npos);
    EXPECT_NE(text.find("#endif /* GYROCAL_H */\n"), std::string::npos);
  }
}

TEST(Export, TheHeadersPartsHaveTheirMarkersFilled) {
  const CPartNames names{"imu0", Numeric::f64, "poly", 12};
  const std::string api = c_part("api-real", names);
  EXPECT_NE(api.find("static inline unsigned imu0_compensate(const double raw_dps[3], double rate_dps[3]) {\n"
                     "  return imu0_poly(&imu0_model, raw_dps, rate_dps);\n}"),
            std::string::npos)
      << api;
  const std::string test = c_part("self-test-real", names);
  EXPECT_NE(test.find("for (k = 0; k < 12u; ++k)"), std::string::npos);
  EXPECT_NE(test.find("IMU0_TOLERANCE_DPS + IMU0_TOLERANCE_PER_DPS"), std::string::npos);
  EXPECT_EQ(test.find("GR_"), std::string::npos);
  // A section that needs the kernel's name, asked for without it, is refused, not written half-made.
  test::expect_error(
      [] {
        c_part("api-fixed", CPartNames{"imu0", Numeric::q31, "", 3});
      },
      {"a marker left in the header's part api-fixed: GR_KERNEL"});
  test::expect_error([] { c_part("no-such-part", CPartNames{}); }, {"no section no-such-part"});
}

TEST(Export, EveryRegisteredModelTypeHasACForm) {
  const PlateauTable& means = models().means;
  for (const ModelType& type : model_types()) {
    const std::unique_ptr<Model> m = type.fit(FitData{means, nullptr, {}}, Json::object());
    const CHeader h = export_c_header(*m, options(Numeric::f64));
    EXPECT_LE(h.accuracy.tolerance_used, 1.0) << type.name;
    EXPECT_NE(h.text.find("a " + type.name + " model"), std::string::npos) << type.name;
  }
}

// The costs the headers state are data/firmware_costs.csv (written by tests/firmware/run.sh
// --update): every model type has a row for each chip that runs each form (f64 on Cortex-M4F only),
// and its header states each of them.
TEST(Export, EveryHeaderStatesItsTypesMeasuredChipCosts) {
  const CsvTable costs = parse_csv_table(builtin_data("firmware_costs.csv"), "firmware_costs.csv");
  const std::size_t model = costs.column("model"), chip = costs.column("chip"), numeric = costs.column("numeric");
  const std::size_t code = costs.column("code_bytes"), data = costs.column("data_bytes"),
                    stack = costs.column("stack_bytes"), instructions = costs.column("instructions_per_sample");
  for (const auto& m : models().all)
    for (Numeric n : {Numeric::f32, Numeric::f64, Numeric::q31}) {
      const CHeader h = export_c_header(*m, options(n));
      int rows = 0;
      for (const CsvTable::Row& r : costs.rows) {
        if (r.fields[model] != m->type() || r.fields[numeric] != to_string(n)) continue;
        ++rows;
        const std::string line =
            fmt::format(" *   {}: {} bytes of code, {} of data, {} of stack at most, {} instructions per sample\n",
                        r.fields[chip], r.fields[code], r.fields[data], r.fields[stack], r.fields[instructions]);
        EXPECT_NE(h.text.find(line), std::string::npos) << m->type() << " " << to_string(n) << ": " << line;
      }
      EXPECT_EQ(rows, n == Numeric::f64 ? 1 : 2) << m->type() << " " << to_string(n);
    }
}

TEST(Export, RefusesWhatItCannotDeliver) {
  const Model& linear = *models().all[0];
  ExportOptions o = options(Numeric::q31);
  o.lsb_per_dps = 0;
  EXPECT_THROW(make_compensator(linear, o), Error);
  // f32 keeps 2e-4 deg/s and four float steps of the rate: up to 5000 deg/s that holds (D28: a fixed
  // 2e-4 deg/s could not, and the header's own self-test failed above 2048 deg/s).
  ExportOptions wide = options(Numeric::f32);
  wide.lsb_per_dps = 0;
  wide.range_dps = 5000;
  const CHeader w = export_c_header(linear, wide);
  EXPECT_LE(w.accuracy.tolerance_used, 1.0);
  EXPECT_GT(w.accuracy.max_error_dps, kF32ToleranceDps) << "not vacuous: beyond the fixed part, inside the relative";
  // A model that gives no rate at all is refused in every form (D28: a poly whose rate scale no
  // float holds). Its Newton iteration cannot converge, in the library as in the kernel: the
  // kernel flags the input, the library gives NaN.
  const auto& poly = dynamic_cast<const PolynomialModel&>(*models().all[2]);
  Json tiny = poly.to_json();
  tiny["rate_scale_dps"] = 1e-300;
  const std::unique_ptr<Model> nan_form = model_from_json(tiny, "tiny");
  EXPECT_TRUE(nan_form->rate_dps(poly.bias_dps() + Eigen::Vector3d(10, -5, 2)).array().isNaN().all());
  for (Numeric n : {Numeric::f32, Numeric::f64})
    test::expect_error([&] { export_c_header(*nan_form, options(n)); }, {"gives no finite rate anywhere"});
  // D42: prefixes that differ in case alone would share their macros: upper case is refused.
  EXPECT_THROW(check_c_prefix("Gyro"), Error);
  for (const char* bad : {"", "1abc", "a-b", "x;y", "abcdefghijklmnopqrstuvwxyz"})
    EXPECT_THROW(check_c_prefix(bad), Error);
  EXPECT_NO_THROW(check_c_prefix("imu_0"));
}

TEST(Export, FlightStackFilesHoldTheOffsetsInRadiansPerSecondAndListWhatIsDropped) {
  const auto& linear = dynamic_cast<const LinearModel&>(*models().all[0]);
  const ExportOptions o = options(Numeric::f32);
  const ParameterFile px4 = export_parameters(linear, FlightStack::px4, o, "bench");
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(px4.offset_rad_s[i], linear.bias_dps()[i] * kPi / 180, 1e-15);
  // One text per value: the float the stack keeps, in the shortest form that reads back to it.
  ASSERT_EQ(px4.parameters.size(), 3u);
  EXPECT_EQ(px4.parameters[0].name, "CAL_GYRO0_XOFF");
  EXPECT_EQ(std::stof(px4.parameters[0].text), static_cast<float>(px4.offset_rad_s[0]));
  EXPECT_NE(px4.text.find("1\t1\tCAL_GYRO0_XOFF\t" + px4.parameters[0].text + "\t9\n"), std::string::npos) << px4.text;
  EXPECT_NE(px4.text.find("CAL_GYRO0_ZOFF"), std::string::npos);
  // The paper's K has scale errors of 11 to 17 %: offsets alone are off by that share of the rate,
  // which for a linear model is the largest singular value of K - I.
  EXPECT_GT(px4.dropped_max_dps, 0.5);
  EXPECT_GT(px4.dropped_percent, 16);
  EXPECT_LT(px4.dropped_percent, 18);
  const ParameterFile ap = export_parameters(linear, FlightStack::ardupilot, o, "");
  EXPECT_NE(ap.text.find("INS_GYROFFS_Y," + ap.parameters[1].text + "\n"), std::string::npos) << ap.text;
  // A gyro with K = I loses nothing.
  const LinearModel exact(linear.bias_dps(), Eigen::Matrix3d::Identity());
  EXPECT_LT(export_parameters(exact, FlightStack::px4, o, "").dropped_max_dps, 1e-9);
  EXPECT_LT(export_parameters(exact, FlightStack::px4, o, "").dropped_percent, 1e-9);
  // D27: a device name or model file name cannot start a line of the file.
  ExportOptions named = o;
  named.model_name = "m\n1\t1\tCAL_GYRO0_XOFF\t100\t9\n.json";
  for (FlightStack stack : {FlightStack::px4, FlightStack::ardupilot}) {
    const ParameterFile f = export_parameters(exact, stack, named, "imu\nINS_GYROFFS_X,5\r\nARMING_CHECK,0");
    std::size_t lines = 0;
    for (std::size_t at = 0; at < f.text.size(); at = f.text.find('\n', at) + 1) {
      const std::string line = f.text.substr(at, f.text.find('\n', at) - at);
      if (line.empty() || line[0] == '#') continue;
      ++lines;
      EXPECT_EQ(line.find("100"), std::string::npos) << line;
      EXPECT_EQ(line.find("ARMING"), std::string::npos) << line;
    }
    EXPECT_EQ(lines, 3u) << f.text;
    EXPECT_EQ(f.text.find('\r'), std::string::npos);
  }
  // D33: an offset no float or gyro holds is refused, not written as inf.
  const LinearModel wild(Eigen::Vector3d(1e308, 0, 0), Eigen::Matrix3d::Identity());
  test::expect_error([&] { export_parameters(wild, FlightStack::px4, o, ""); }, {"x offset would be 1e+308 deg/s"});
  // A hand-held model's accelerometer part: offsets b_a and scales 1 / K_a(i, i), the stacks'
  // (raw - offset) * scale; the cross-axis terms are what is dropped.
  LinearModel hand(linear.bias_dps(), Eigen::Matrix3d::Identity());
  Eigen::Matrix3d K_a;
  K_a << 1.02, 0.01, 0, 0, 0.98, 0, 0, 0, 1.0;
  hand.set_accel(Eigen::Vector3d(0.25, -0.35, 0.5), K_a);
  const ParameterFile hp = export_parameters(hand, FlightStack::px4, o, "");
  ASSERT_EQ(hp.parameters.size(), 9u);
  EXPECT_EQ(hp.parameters[3].name, "CAL_ACC0_XOFF");
  EXPECT_EQ(hp.parameters[3].value, 0.25f);
  EXPECT_EQ(hp.parameters[6].name, "CAL_ACC0_XSCALE");
  EXPECT_FLOAT_EQ(hp.parameters[6].value, static_cast<float>(1 / 1.02));
  EXPECT_FLOAT_EQ(hp.parameters[7].value, static_cast<float>(1 / 0.98));
  // (S K_a - I) has the one off-diagonal term 0.01 / 1.02.
  EXPECT_NEAR(hp.accel_dropped_percent, 100 * 0.01 / 1.02, 1e-9);
  const Eigen::Vector3d f = (Eigen::Vector3d(1, 2, 3) - Eigen::Vector3d(0.25, -0.35, 0.5)).cwiseProduct(hp.accel_scale);
  EXPECT_NEAR(f[1], hand.accel_correction()->specific_force_mps2(Eigen::Vector3d(1, 2, 3))[1], 1e-12);
  const ParameterFile ha = export_parameters(hand, FlightStack::ardupilot, o, "");
  EXPECT_NE(ha.text.find("\nINS_ACCSCAL_Z,1\n"), std::string::npos) << ha.text;
  K_a(0, 0) = 0.7;  // a scale ArduPilot does not take
  hand.set_accel(Eigen::Vector3d::Zero(), K_a);
  test::expect_error([&] { export_parameters(hand, FlightStack::ardupilot, o, ""); },
                     {"INS_ACCSCAL_X would be 1.429: ArduPilot takes scales from 0.8 to 1.2"});
  // A network's zero-rate output is found by solving the network.
  const Model& nn = *models().all[4];
  const ParameterFile from_nn = export_parameters(nn, FlightStack::ardupilot, o, "");
  EXPECT_LT(nn.rate_dps(from_nn.offset_rad_s * 180 / kPi).cwiseAbs().maxCoeff(), 1e-6);
}

// FIPS 180-2, appendix B: the three examples.
TEST(Sha256, MatchesTheStandardsExamples) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  // Across block boundaries in pieces: the same digest as at once.
  Sha256 h;
  const std::string text(200, 'q');
  for (std::size_t k = 0; k < text.size(); k += 7) h.update(std::string_view(text).substr(k, 7));
  EXPECT_EQ(h.hex_digest(), sha256_hex(text));
}

}  // namespace
}  // namespace gyrocal
