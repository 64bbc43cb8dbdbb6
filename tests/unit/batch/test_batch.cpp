// The production line's parts: the spec reader and its refusals, the verdict and its margins,
// shards, serial numbers, the SQLite results database (one run per input, the schema checked),
// and the yield page made from it.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <set>
#include <string>
#include <unistd.h>

#include "gyrocal/batch/batch.hpp"
#include "gyrocal/batch/results_db.hpp"
#include "gyrocal/batch/spec.hpp"
#include "gyrocal/batch/unit.hpp"
#include "gyrocal/batch/yield_report.hpp"
#include "gyrocal/core/error.hpp"

namespace gyrocal {
namespace {

const std::string kSpec = R"json({
  "format": "gyrocal.batch/1", "name": "t", "procedure": "multi-position",
  "serial": {"from": "file-name", "pattern": "unit-([A-Z0-9]+)"},
  "outputs": {"c_header": "f64", "px4": true},
  "limits": [{"figure": "gyro_bias_dps", "max": 5}, {"figure": "gyro_scale_error_percent", "min": -1, "max": 3}]
})json";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

std::string refusal(const std::string& text) {
  try {
    parse_batch_spec(text, "line.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(BatchSpec, ReadsWhatItNames) {
  const BatchSpec s = parse_batch_spec(kSpec, "line.json");
  EXPECT_EQ(s.procedure, LineProcedure::multi_position);
  EXPECT_EQ(s.serial.kind, SerialSource::Kind::file_name);
  ASSERT_TRUE(s.c_header.has_value());
  EXPECT_EQ(*s.c_header, Numeric::f64);
  EXPECT_TRUE(s.write_px4);
  EXPECT_FALSE(s.write_report);
  ASSERT_EQ(s.limits.size(), 2u);
  EXPECT_EQ(s.limits[0].max, 5);
  EXPECT_TRUE(std::isinf(s.limits[0].min) && s.limits[0].min < 0);
  EXPECT_EQ(s.limits[1].min, -1);
  EXPECT_EQ(s.sha256.size(), 64u);
  EXPECT_NE(parse_batch_spec(replaced(kSpec, "\"t\"", "\"u\""), "x").sha256, s.sha256);
}

TEST(BatchSpec, RefusesWhatItCannotJudge) {
  EXPECT_NE(refusal(replaced(kSpec, "\"max\": 5", "\"maximum\": 5")).find("limits[0].maximum: unknown key"),
            std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "gyro_bias_dps", "gyro_bias")).find("one of gyro_bias_dps"), std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "gyro_bias_dps", "gyro_thermal_drift_dps")).find("multi-position procedure gives"),
            std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "\"min\": -1", "\"min\": 4")).find("not below min"), std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "gyro_scale_error_percent", "gyro_bias_dps")).find("one limit per figure"),
            std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "{\"figure\": \"gyro_bias_dps\", \"max\": 5}", "{\"figure\": \"gyro_bias_dps\"}"))
                .find("a bound"),
            std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "multi-position", "tumble")).find("multi-position, ferraris"), std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "unit-([A-Z0-9]+)", "unit-(")).find("regular expression"), std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "\"f64\"", "\"q31\"")).find("lsb_per_dps"), std::string::npos);
  EXPECT_NE(refusal(replaced(kSpec, "batch/1", "batch/2")).find("gyrocal.batch/1"), std::string::npos);
  const std::string thermal =
      replaced(replaced(kSpec, "multi-position", "thermal"), "gyro_bias_dps", "gyro_thermal_drift_dps");
  EXPECT_NE(refusal(replaced(thermal, "gyro_scale_error_percent", "gyro_residual_rms_dps")).find("px4"),
            std::string::npos);
  // a rate table names its plan, and its noise figures a static part
  const std::string rt = replaced(kSpec, "\"multi-position\"", "\"rate-table\", \"plan\": \"no-such-plan.json\"");
  EXPECT_NE(refusal(rt).find("no-such-plan.json"), std::string::npos);
}

TEST(BatchVerdict, MarginsInUnitsAndStandardErrors) {
  LimitSpec l{"gyro_bias_dps", -INFINITY, 5};
  LimitVerdict v = judge(l, 4, 0.25);
  EXPECT_TRUE(v.pass);
  EXPECT_DOUBLE_EQ(v.margin, 1);
  ASSERT_TRUE(v.margin_sigma.has_value());
  EXPECT_DOUBLE_EQ(*v.margin_sigma, 4);
  EXPECT_EQ(v.unit, "deg/s");
  v = judge(l, 5.5, std::nullopt);
  EXPECT_FALSE(v.pass);
  EXPECT_DOUBLE_EQ(v.margin, -0.5);
  EXPECT_FALSE(v.margin_sigma.has_value());
  EXPECT_TRUE(judge(l, 5, std::nullopt).pass);  // on the bound passes
  EXPECT_FALSE(judge(l, NAN, std::nullopt).pass);
  LimitSpec both{"gyro_scale_error_percent", 1, 3};
  EXPECT_DOUBLE_EQ(judge(both, 1.5, std::nullopt).margin, 0.5);
  EXPECT_FALSE(judge(both, 0.5, std::nullopt).pass);
}

TEST(BatchShard, EveryLogInExactlyOneShare) {
  EXPECT_EQ(parse_shard("2/4").index, 1u);
  EXPECT_EQ(parse_shard("2/4").count, 4u);
  for (const char* bad : {"0/4", "5/4", "1", "a/b", "1/0", "1/4x", "-1/4"})
    EXPECT_THROW(parse_shard(bad), Error) << bad;
  std::size_t counts[4] = {};
  for (int k = 0; k < 400; ++k) {
    const std::string log = "station/unit-" + std::to_string(k) + ".csv";
    int in = 0;
    for (std::size_t s = 0; s < 4; ++s)
      if (in_shard(log, Shard{s, 4})) ++in, ++counts[s];
    EXPECT_EQ(in, 1) << log;
    EXPECT_EQ(in_shard(log, Shard{2, 4}), in_shard("/elsewhere/unit-" + std::to_string(k) + ".csv", Shard{2, 4}));
  }
  for (std::size_t c : counts) EXPECT_GT(c, 60u);  // a fair share each (100 expected)
}

TEST(BatchSerial, FromTheNameOrAComment) {
  SerialSource name{SerialSource::Kind::file_name, "unit-([A-Z0-9]+)\\.csv"};
  EXPECT_EQ(serial_from_name(name, "/a/b/unit-A17.csv"), "A17");
  EXPECT_THROW(serial_from_name(name, "/a/unit-A17/log.csv"), Error);  // the folder does not count
  SerialSource whole{SerialSource::Kind::file_name, "[0-9]{4}"};
  EXPECT_EQ(serial_from_name(whole, "board_0042_run.ulg"), "0042");
  SerialSource header{SerialSource::Kind::header, "serial"};
  EXPECT_EQ(serial_from_header(header, "# gyrocal log\n# serial: B-9\nt,gx\n"), "B-9");
  EXPECT_EQ(serial_from_header(header, "# gyrocal-stream/1 sensor=MPU-6050 serial=C3 odr_hz=100\n"), "C3");
  EXPECT_THROW(serial_from_header(header, "# myserial: X\nt,gx\n"), Error);
  EXPECT_THROW(serial_from_header(header, "t,gx\n# serial\n"), Error);
  EXPECT_TRUE(valid_serial("U00001"));
  for (const char* bad : {"", ".hidden", "a/b", "a b", "..", "x\n"}) EXPECT_FALSE(valid_serial(bad)) << bad;
}

std::string fmt_serial(int k) { return "U" + std::to_string(1000 + k); }

UnitResult fake_unit(const std::string& serial, const std::string& sha, bool pass, double bias) {
  UnitResult u;
  u.log_path = "logs/unit-" + serial + ".csv";
  u.input_sha256 = sha;
  u.input_bytes = 1000;
  u.serial = serial;
  u.pass = pass;
  u.reason = pass ? "" : "gyro_bias_dps above its max";
  u.parameters.push_back({"gyro_bias_x_dps", bias, 0.01, "deg/s"});
  u.verdicts.push_back(judge(LimitSpec{"gyro_bias_dps", -INFINITY, 5}, bias, 0.01));
  u.outputs.push_back({serial + "-model.json", "model", "{}\n"});
  return u;
}

TEST(ResultsDb, OneRunPerInputAndTheSchemaChecked) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("gyrocal-db-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "r.sqlite").string();
  const BatchSpec spec = parse_batch_spec(kSpec, "line.json");
  {
    ResultsDb db(path);
    db.prepare(spec);
    db.prepare(spec);  // twice: nothing new
    for (int k = 0; k < 20; ++k) {
      const UnitResult u = fake_unit(fmt_serial(k), "sha" + std::to_string(k), k % 4 != 0, k % 4 ? 1.0 + 0.1 * k : 6.0);
      RunRecord run{&u,
                    "station",
                    "2026-12-24T10:00:00.000Z",
                    "2026-12-24T1" + std::to_string(k / 10) + ":00:00.000Z",
                    "",
                    {{"model", "m.json"}}};
      EXPECT_TRUE(db.add_run(spec, run));
      EXPECT_FALSE(db.add_run(spec, run));  // the same input again: nothing added
    }
    EXPECT_EQ(db.done_inputs(spec.sha256).size(), 20u);
    EXPECT_TRUE(db.done_inputs("other").empty());
    const auto rows = db.sql().query("SELECT count(*), sum(verdict = 'fail') FROM runs");
    EXPECT_EQ(rows[0][0], std::string("20"));
    EXPECT_EQ(rows[0][1], std::string("5"));
    const auto p = db.sql().query(
        "SELECT value, standard_error, unit FROM parameters p JOIN runs r ON r.run_id = p.run_id "
        "WHERE r.serial = $1",
        {fmt_serial(3)});
    ASSERT_EQ(p.size(), 1u);
    EXPECT_DOUBLE_EQ(std::stod(*p[0][0]), 1.3);
    EXPECT_EQ(p[0][2], std::string("deg/s"));
    YieldReport y = yield_report(db.sql(), {}, "");
    EXPECT_EQ(y.units, 20u);
    EXPECT_EQ(y.runs, 20u);
    EXPECT_EQ(y.failing_units, 5u);
    EXPECT_EQ(y.passed_runs, 15u);
    EXPECT_NE(y.html.find("gyro_bias_dps: control chart"), std::string::npos);
    EXPECT_NE(y.html.find("data-table=\"failing\""), std::string::npos);
  }
  {
    ResultsDb db(path);
    db.sql().query("UPDATE schema_info SET value = 'gyrocal.results/9' WHERE key = 'schema'");
    EXPECT_THROW(db.prepare(spec), Error);
  }
  std::ofstream(dir / "text.sqlite") << "not a database\n";
  EXPECT_THROW(ResultsDb((dir / "text.sqlite").string()).prepare(spec), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gyrocal
