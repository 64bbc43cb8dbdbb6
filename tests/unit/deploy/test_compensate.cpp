#include <cmath>

#include "gyrocal/deploy/compensate.hpp"
#include "gyrocal/models/linear.hpp"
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

TEST(Compensate, FileAndMemoryAgreeForTheLinearModel) {
  const Fixture f;
  expect_file_matches_memory(fit_linear(f.means), f.log, "linear");
}

TEST(Compensate, FileAndMemoryAgreeForTheNetwork) {
  const Fixture f;
  const NnFit nn = fit_nn(FitData{f.means, nullptr}, NnSettings{});
  expect_file_matches_memory(*nn.model, f.log, "nn");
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

}  // namespace
}  // namespace gyrocal
