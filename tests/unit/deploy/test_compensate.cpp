#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <iterator>

#include "gyrocal/core/files.hpp"
#include "gyrocal/core/number_text.hpp"
#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/models/nn.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// A calibration and a separate log to compensate, both simulated on the mpu6050 profile.
struct Fixture {
  PlateauTable means = test::simulated_means(load_device("mpu6050"), 40, 3);
  RateLog log = [] {
    RateListPlanOptions o;
    o.rates_dps = {-25, 0.5, 10};
    o.frames = {Frame::outer, Frame::inner};
    o.timing.hold_s = 20;
    return simulate(make_rate_list_plan(o), load_device("mpu6050"), SimOptions(4));
  }();
};

// The streamed file compensation and the in-memory one give the same rates, to the output's
// resolution (1e-6 deg/s), and keep every other column exactly.
void expect_file_matches_memory(const Model& model, const RateLog& log, const std::string& name) {
  const auto dir = test::temp_dir("compensate-" + name);
  const std::string in = (dir / "in.csv").string(), out = (dir / "out.csv").string();
  write_log(in, log);
  const CompensateSummary summary = compensate_file(model, in, out);
  EXPECT_EQ(summary.rows, log.rows());
  const RateLog from_file = read_log(out);
  const RateLog in_memory = compensate_log(model, log);
  ASSERT_EQ(from_file.names, in_memory.names);
  ASSERT_EQ(from_file.rows(), in_memory.rows());
  for (std::size_t c = 0; c < in_memory.names.size(); ++c) {
    const std::string& column = in_memory.names[c];
    const bool rate = column == "gx" || column == "gy" || column == "gz";
    for (std::size_t r = 0; r < in_memory.rows(); ++r) {
      const double a = from_file.columns[c][r], b = in_memory.columns[c][r];
      if (rate) {
        ASSERT_NEAR(a, b, 0.5e-6 + 1e-12 * std::abs(b)) << column << " row " << r;
      } else {
        ASSERT_EQ(a, b) << column << " row " << r;
      }
    }
  }
}

// The options are checked before anything is read or written.
TEST(Compensate, SettingsOutOfRangeAreUsageErrors) {
  CompensateOptions o;
  o.resolution_dps = 0;
  test::expect_error([&] { o.validate(); }, {"resolution must be more than 0"}, ErrorKind::usage);
  o.resolution_dps = 1e-6;
  o.read.gyro_lsb_per_dps = -131;
  test::expect_error([&] { o.validate(); }, {"--lsb-per-dps", "-131"}, ErrorKind::usage);
  o.read.gyro_lsb_per_dps = 131;
  o.read.accel_lsb_per_g = NAN;
  test::expect_error([&] { o.validate(); }, {"--accel-lsb-per-g"}, ErrorKind::usage);
  o.read.accel_lsb_per_g = 16384;
  EXPECT_NO_THROW(o.validate());
}

TEST(Compensate, FileAndMemoryAgreeForTheLinearModel) {
  const Fixture f;
  expect_file_matches_memory(fit_linear(f.means), f.log, "linear");
}

TEST(Compensate, FileAndMemoryAgreeForTheNetwork) {
  const Fixture f;
  const NnFit nn = fit_nn(FitData{f.means, nullptr, {}}, NnSettings{});
  expect_file_matches_memory(*nn.model, f.log, "nn");
}

// The thread count a caller gives is honoured and changes nothing: one core or all, the same bytes
// (the network's batch prediction, the formatting pieces and the log writer alike).
TEST(Compensate, OneThreadGivesTheSameBytesAsAll) {
  const Fixture f;
  const NnFit nn = fit_nn(FitData{f.means, nullptr, {}}, NnSettings{});
  const auto dir = test::temp_dir("compensate-threads");
  const std::string in = (dir / "in.csv").string();
  write_log(in, f.log, "", 1);
  std::string text[2];
  for (unsigned threads : {0u, 1u}) {
    CompensateOptions o;
    o.read.threads = threads;
    const std::string out = (dir / fmt::format("out{}.csv", threads)).string();
    compensate_file(*nn.model, in, out, o);
    text[threads] = read_text_file(out);
  }
  EXPECT_EQ(text[0], text[1]);
  EXPECT_GT(text[0].size(), 1000u);
}

// The file's text, byte for byte, is the rates rounded half away from zero to the resolution and
// every number in the writer's shortest form: for rates at exact halves of the resolution, at
// +-0, beyond the millionths' range, and at a coarser resolution; over enough rows for several
// blocks and every piece of each.
TEST(Compensate, TheFileIsTheRoundedRatesInTheWritersForm) {
  const LinearModel identity(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());  // the output is the input, rounded
  RateLog log;
  const std::size_t n = 200'000;
  std::vector<double> t(n), g[3];
  for (auto& c : g) c.resize(n);
  const double specials[] = {0.0000005,      -0.0000005, 0.0000015, -0.0, 1e-7,  -2.5e-6,
                             123456.7890125, 9.5e9,      -1.25e12,  0.1,  1e300, -3.000001};
  for (std::size_t r = 0; r < n; ++r) {
    t[r] = 0.001 * static_cast<double>(r);
    g[0][r] = specials[r % std::size(specials)];
    g[1][r] = std::sin(0.001 * static_cast<double>(r)) * 300.0;
    g[2][r] = static_cast<double>(r % 1000) * 1.0000005;
  }
  log.add_column("t", t);
  log.add_column("gx", g[0]);
  log.add_column("gy", g[1]);
  log.add_column("gz", g[2]);
  log.add_column("temp", std::vector<double>(n, 25.125));
  const auto dir = test::temp_dir("compensate-bytes");
  const std::string in = (dir / "in.csv").string();
  write_log(in, log);
  const RateLog read = read_log(in);
  for (double resolution : {1e-6, 1e-3}) {
    const std::string out = (dir / "out.csv").string();
    CompensateOptions o;
    o.resolution_dps = resolution;
    compensate_file(identity, in, out, o);
    std::string expected;
    append_csv_header(expected, read.names);
    for (std::size_t r = 0; r < n; ++r)
      for (std::size_t c = 0; c < read.columns.size(); ++c) {
        double v = read.columns[c][r];
        if (c >= 1 && c <= 3) {
          const double scale = 1.0 / resolution;
          v = std::round(v * scale) / scale;
          if (v == 0.0) v = 0.0;
        }
        append_csv_number(expected, v);
        expected.push_back(c + 1 < read.columns.size() ? ',' : '\n');
      }
    std::ifstream file(out, std::ios::binary);
    const std::string text((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text, expected) << "resolution " << resolution;
  }
}

TEST(Compensate, TheOutputIsNeverTheInput) {
  const Fixture f;
  const auto dir = test::temp_dir("compensate-self");
  const std::string in = (dir / "in.csv").string();
  write_log(in, f.log);
  const std::string before = read_text_file(in);
  test::expect_error([&] { compensate_file(fit_linear(f.means), in, in); },
                     {"is the input", "inputs are never overwritten"}, ErrorKind::usage);
  EXPECT_EQ(read_text_file(in), before);
}

// The rows of n x 3 arrays (the Python module's path) give compensate_log's bits, on any number of
// threads: the linear model's own row path, the block path of the others, and the general path of a
// model with an accelerometer part given the accelerometer.
TEST(CompensateRows, TheSameBitsAsCompensateLog) {
  const Fixture f;
  const RateLog& log = f.log;
  const std::size_t n = log.rows();
  std::vector<double> rows(3 * n), accel(3 * n);
  for (std::size_t r = 0; r < n; ++r)
    for (int i = 0; i < 3; ++i) {
      rows[3 * r + static_cast<std::size_t>(i)] = log.raw_dps(i)[r];
      accel[3 * r + static_cast<std::size_t>(i)] = (i == 2 ? 9.8 : 0.1) + 1e-3 * static_cast<double>(r % 7);
    }
  LinearModel hand = fit_linear(f.means);
  Eigen::Matrix3d Ka = Eigen::Matrix3d::Identity() * 1.01;
  Ka(0, 1) = 0.004;
  hand.set_accel(Eigen::Vector3d(0.05, -0.02, 0.1), Ka);
  hand.set_g_sensitivity(Eigen::Matrix3d::Identity() * 0.002);
  const std::unique_ptr<Model> poly = find_model_type("poly").fit({f.means, nullptr, {}}, Json::object());
  const LinearModel linear = fit_linear(f.means);
  const std::vector<const Model*> models = {&linear, poly.get(), &hand};
  for (const Model* model : models) {
    RateLog with = log;
    const bool has_accel = model->accel_correction() != nullptr;
    if (has_accel)
      for (int i = 0; i < 3; ++i) {
        std::vector<double> a(n);
        for (std::size_t r = 0; r < n; ++r) a[r] = accel[3 * r + static_cast<std::size_t>(i)];
        with.add_column(std::string("a") + "xyz"[i], a);
      }
    const RateLog want = compensate_log(*model, with);
    for (unsigned threads : {1u, 0u}) {
      SampleRows in;
      in.gyro_dps = rows.data();
      in.accel_mps2 = has_accel ? accel.data() : nullptr;
      in.n = n;
      std::vector<double> got(3 * n), force(3 * n);
      compensate_rows(*model, in, got.data(), force.data(), threads);
      for (std::size_t r = 0; r < n; ++r)
        for (int i = 0; i < 3; ++i) {
          ASSERT_EQ(got[3 * r + static_cast<std::size_t>(i)], want.raw_dps(i)[r]) << model->type() << " row " << r;
          if (has_accel) {
            ASSERT_EQ(force[3 * r + static_cast<std::size_t>(i)], want.column(std::string("a") + "xyz"[i])[r]);
          }
        }
    }
  }
  // What a model needs and the rows lack is refused before anything is written.
  SampleRows bare;
  bare.gyro_dps = rows.data();
  bare.n = n;
  std::vector<double> out(3 * n);
  test::expect_error([&] { compensate_rows(hand, bare, out.data()); }, {"g-sensitivity", "accel"});
}

}  // namespace
}  // namespace gyrocal
