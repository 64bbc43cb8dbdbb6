#include <cmath>
#include <memory>

#include "gyrocal/paper/reproduce.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

bool any_finding(const Reproduction& r, std::initializer_list<std::string> parts) {
  for (const std::string& f : r.findings) {
    bool all = true;
    for (const std::string& p : parts) all = all && f.find(p) != std::string::npos;
    if (all) return true;
  }
  return false;
}

class Reproduce : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ReproduceOptions o;
    o.seeds = 20;
    owned = std::make_unique<Reproduction>(reproduce(paper_tables(), o));
    result = owned.get();
  }
  static void TearDownTestSuite() { owned.reset(); }
  static inline std::unique_ptr<Reproduction> owned;
  static inline const Reproduction* result = nullptr;
};

// Found by fuzzing: a group number beyond int was converted with undefined behaviour; and the
// tables take only finite numbers (D13).
TEST(ReproduceTables, SettingsOutOfRangeAreUsageErrors) {
  for (const int seeds : {0, -1, ReproduceOptions::kMaxSeeds + 1}) {
    ReproduceOptions o;
    o.seeds = seeds;
    test::expect_error([&] { o.validate(); }, {"--seeds", "1 to 10000"}, ErrorKind::usage);
  }
  EXPECT_NO_THROW(ReproduceOptions{}.validate());
}

TEST(ReproduceTables, BadNumbersAreRefusedWithTheirFile) {
  const std::string table1 = "rate_dps,x_dps,y_dps,z_dps\n-1,-1.1,0,0\n1,1.1,0,0\n";
  const std::string k = "a,b,c\n1,0,0\n0,1,0\n0,0,1\n";
  const std::string head = "group,rate_dps,raw_x,raw_y,raw_z,trad_x,nn_x,trad_err,nn_err\n";
  EXPECT_NO_THROW(parse_paper_tables(table1, k, head + "1,1,1,0,0,1,1,0,0\n", "t/"));
  test::expect_error([&] { parse_paper_tables(table1, k, head + "7.8e21,1,1,0,0,1,1,0,0\n", "t/"); },
                     {"t/validation.csv:2", "group"});
  test::expect_error(
      [&] { parse_paper_tables("rate_dps,x_dps,y_dps,z_dps\n-1,nan,0,0\n", k, head + "1,1,1,0,0,1,1,0,0\n", "t/"); },
      {"t/table1_outer_frame_means.csv:2", "finite number"});
}

TEST_F(Reproduce, TablesMatchTheTranscription) {
  const PaperTables t = paper_tables();
  ASSERT_EQ(t.rate_dps.size(), 23u);
  ASSERT_EQ(t.validation.size(), 6u);
  EXPECT_EQ(t.K(0, 0), 1.1804);
  EXPECT_EQ(t.validation[5].raw_dps[0], -81.74);  // as printed
  const PaperTables from_files = read_paper_tables(test::source_dir() + "/data/paper");
  EXPECT_EQ(from_files.mean_dps, t.mean_dps);
}

TEST_F(Reproduce, Table1LineAgreesWithHandArithmetic) {
  // By hand (NOTES.md of the transcription): scale 1.1679, bias 0.0857; without +-1.0 and
  // +-1.6: 1.1679 and -0.0932.
  EXPECT_NEAR(result->line_all.scale, 1.1679, 5e-5);
  EXPECT_NEAR(result->line_all.bias_dps, 0.0857, 5e-5);
  EXPECT_NEAR(result->line_sensed.scale, 1.1679, 5e-5);
  EXPECT_NEAR(result->line_sensed.bias_dps, -0.0932, 5e-5);
  EXPECT_EQ(result->line_sensed.points, 19u);
  std::vector<double> unsensed;
  for (std::size_t k = 0; k < result->sensed.size(); ++k)
    if (!result->sensed[k]) unsensed.push_back(result->tables.rate_dps[k]);
  EXPECT_EQ(unsensed, (std::vector<double>{-1.6, -1.0, 1.0, 1.6}));
  EXPECT_NEAR(result->slope_y, -0.0014, 5e-5);
  EXPECT_NEAR(result->slope_z, 0.0001, 5e-5);
}

TEST_F(Reproduce, TraditionalRowAgreesWithHandArithmetic) {
  // 34.92 / 1.1804 = 29.58 and -58.53 / 1.1804 = -49.58; the cross-axis terms of K move them by
  // less than 0.02 deg/s. 2.51 / 1.1804 = 2.13 and -3.97 / 1.1804 = -3.36, not the printed 1.27, -2.61.
  EXPECT_NEAR(result->trad_published_K_x_dps[3], 29.58, 0.02);
  EXPECT_NEAR(result->trad_published_K_x_dps[4], -49.58, 0.02);
  EXPECT_NEAR(result->trad_published_K_x_dps[1], 2.13, 0.01);
  EXPECT_NEAR(result->trad_published_K_x_dps[2], -3.36, 0.01);
  // With Table 1's line: (2.51 - 0.0857) / 1.1679 = 2.0757, error 0.08; (-3.97 - 0.0857) / 1.1679 = -3.4726, error
  // 0.47.
  EXPECT_NEAR(result->trad_line_x_dps[1], 2.0757, 1e-3);
  EXPECT_NEAR(result->trad_line_x_dps[2], -3.4726, 1e-3);
  EXPECT_TRUE(any_finding(*result, {"Group 2", "1.27"}));
  EXPECT_TRUE(any_finding(*result, {"Group 3", "-2.61"}));
  EXPECT_FALSE(any_finding(*result, {"Group 4 (+30"}));  // reproduced: no finding
}

TEST_F(Reproduce, InconsistenciesAreFoundByTheArithmetic) {
  EXPECT_TRUE(any_finding(*result, {"Group 6", "-81.74", "misprint"}));
  EXPECT_EQ(result->raw_used_dps[5][0], 81.74);
  EXPECT_TRUE(any_finding(*result, {"not monotonic", "+1.6 deg/s reads 3.78", "+2.5 deg/s reads 2.91"}));
  EXPECT_TRUE(any_finding(*result, {"1.1804"}));
  // The headline ratios as published: 0.73 / 0.20 and 0.39 / 0.15.
  EXPECT_TRUE(any_finding(*result, {"+2 deg/s", "= 3.65"}));
  EXPECT_TRUE(any_finding(*result, {"-3 deg/s", "= 2.60"}));
}

TEST_F(Reproduce, RetrainedNetworkDoesNotBeatTheLineAtLowRates) {
  // The report's finding: the paper's traditional/network error ratios at +2 and -3 deg/s
  // (3.65 and 2.60) are not reproduced. Retrained on Table 1, the network's median error over
  // the seeds is larger than that of Table 1's line at both rates, so the ratio is below 1.
  ASSERT_EQ(result->seeds, 20);
  for (std::size_t g : {std::size_t{1}, std::size_t{2}}) {
    const double rate = result->tables.validation[g].rate_dps;
    const double line_error = std::abs(result->trad_line_x_dps[g] - rate);
    EXPECT_LT(line_error / result->nn_median_err_dps[g], 1.0) << rate << " deg/s";
    // The seeds give different networks: the quartiles of their errors are apart.
    EXPECT_GT(result->nn_q3_err_dps[g] - result->nn_q1_err_dps[g], 0.01) << rate << " deg/s";
  }
}

TEST_F(Reproduce, ReportInTextAndMarkdown) {
  // (The simulated profile against Table 1 is checked in Sim.PaperProfileReproducesTable1AboveTheBlindZone.)
  ASSERT_EQ(result->simulated_x_dps.size(), result->tables.rate_dps.size());
  const std::string text = reproduction_text(*result);
  EXPECT_NE(text.find("Table 1"), std::string::npos);
  const std::string md = reproduction_markdown(*result, "a.png", "b.png");
  EXPECT_NE(md.find("![Table 1 calibration curve](a.png)"), std::string::npos);
}

}  // namespace
}  // namespace gyrocal
