#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/segment/plateau.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(ModelIo, LinearModelReadsBackExactly) {
  const auto dir = test::temp_dir("model");
  Eigen::Matrix3d K;
  K << 1.0 / 3.0, 1e-17, -0.036400000000000001, -0.0014, 1.1152, 2.0 / 7.0, 1e-300, 0.0009, 1.1075;
  LinearModel m(Eigen::Vector3d(0.1, -1.0 / 9.0, 3e-5), K);
  m.plateaus = 69;
  m.condition_number = 18.789123456789;
  m.residual_rms_dps = {0.1, 0.2, 1.0 / 3.0};
  m.bias_sd_dps = {1e-3, 2e-3, 3e-3};
  m.K_sd = K * 0.001;
  const std::string path = (dir / "m.json").string();
  save_model(path, m);
  const auto back = load_model(path);
  ASSERT_EQ(back->type(), "linear");
  const auto& l = dynamic_cast<const LinearModel&>(*back);
  EXPECT_EQ(l.K(), m.K());
  EXPECT_EQ(l.bias_dps(), m.bias_dps());
  EXPECT_EQ(l.condition_number, m.condition_number);
  EXPECT_EQ(l.residual_rms_dps, m.residual_rms_dps);
  EXPECT_EQ(l.K_sd, m.K_sd);
  EXPECT_EQ(back->to_json(), m.to_json());
}

TEST(ModelIo, BadModelFilesAreRefusedClearly) {
  const auto dir = test::temp_dir("badmodel");
  auto load = [&](const std::string& text) {
    const std::string path = (dir / "m.json").string();
    test::write_file(path, text);
    load_model(path);
  };
  test::expect_error(
      [&] {
        load(R"({"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0, 0, 0], "K": [[1, 0, 0], [0, 1, 0]]})");
      },
      {"m.json", "K: expected 3 rows of 3 numbers"});
  test::expect_error(
      [&] {
        load(R"({"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0, 0], "K": [[1,0,0],[0,1,0],[0,0,1]]})");
      },
      {"bias_dps: expected an array of 3 numbers"});
  test::expect_error(
      [&] {
        load(
            R"({"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0, 0, 0], "K": [[1,0,0],[0,1,0],[0,0,0]]})");
      },
      {"K: the scale-factor matrix is singular"});
  test::expect_error([&] { load(R"({"format": "gyrocal.model/1", "type": "magic"})"); },
                     {"unknown model type 'magic'", "linear"});
  test::expect_error([&] { load(R"({"format": "gyrocal.model/2", "type": "linear"})"); },
                     {"expected \"gyrocal.model/1\""});
  test::expect_error([&] { load("{\n\"format\": \"gyrocal.model/1\",\n\"type\": linear\n}"); },
                     {"m.json:3:", "invalid JSON"});
  // A key given twice, at the top or nested: neither value is taken.
  test::expect_error(
      [&] {
        load(R"({"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0, 0, 0], "bias_dps": [1, 1, 1],
                 "K": [[1,0,0],[0,1,0],[0,0,1]]})");
      },
      {"m.json", "the key \"bias_dps\" appears twice"});
  test::expect_error(
      [&] {
        load(R"({"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0, 0, 0], "K": [[1,0,0],[0,1,0],[0,0,1]],
                 "fit": {"rms_dps": 1, "rms_dps": 2}})");
      },
      {"the key \"rms_dps\" appears twice"});
  test::expect_error([&] { load_model((dir / "missing.json").string()); }, {"missing.json", "cannot open"});
  test::expect_error([] { find_model_type("cubic"); }, {"unknown model 'cubic'", "linear"}, ErrorKind::usage);
}

TEST(ModelIo, PlateauMeansReadBackExactly) {
  const auto dir = test::temp_dir("means");
  PlateauTable t;
  for (int k = 0; k < 4; ++k) {
    Plateau p;
    p.axis = k % 3;
    p.rate_dps = k * 1.6 - 2.5;
    p.n = 11600 + static_cast<std::size_t>(k);
    p.raw_dps = {1.0 / 3.0 + k, -2.0 / 7.0, 1e-9};
    p.raw_sd_dps = {0.0341, 0.0342, 0.0343};
    p.true_dps = {0, 0, 0};
    p.true_dps[p.axis] = p.rate_dps;
    p.t_start_s = k * 125.0 + 2;
    p.t_end_s = k * 125.0 + 118;
    t.rows.push_back(p);
  }
  const std::string path = (dir / "means.csv").string();
  write_means(path, t, "test table");
  const PlateauTable back = read_means(path);
  ASSERT_EQ(back.rows.size(), t.rows.size());
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    EXPECT_EQ(back.rows[k].axis, t.rows[k].axis);
    EXPECT_EQ(back.rows[k].rate_dps, t.rows[k].rate_dps);
    EXPECT_EQ(back.rows[k].n, t.rows[k].n);
    EXPECT_EQ(back.rows[k].raw_dps, t.rows[k].raw_dps);
    EXPECT_EQ(back.rows[k].raw_sd_dps, t.rows[k].raw_sd_dps);
    EXPECT_EQ(back.rows[k].true_dps, t.rows[k].true_dps);
    EXPECT_EQ(back.rows[k].t_end_s, t.rows[k].t_end_s);
  }
  test::expect_error([] { parse_means("axis,rate_dps,n,gx,gy,gz\n", "m.csv"); },
                     {"m.csv:1:", "missing column 'sd_gx'"});
  const std::string header = "axis,rate_dps,n,gx,gy,gz,sd_gx,sd_gy,sd_gz,wx,wy,wz\n";
  test::expect_error([&] { parse_means(header + "w,1,10,1,2,3,0,0,0,1,0,0\n", "m.csv"); }, {"m.csv:2:", "x, y or z"});
  test::expect_error([&] { parse_means(header + "x,1,10,1,two,3,0,0,0,1,0,0\n", "m.csv"); },
                     {"m.csv:2:", "column 'gy'", "'two'"});
  test::expect_error([&] { parse_means(header + "x,1,10,1,2,3\n", "m.csv"); }, {"m.csv:2:", "truncated"});
}

TEST(DeviceIo, BuiltInProfilesLoadAndRoundTrip) {
  for (const std::string& name : builtin_device_names()) {
    const DeviceProfile d = load_device(name);
    EXPECT_EQ(d.name, name);
    const DeviceProfile back = profile_from_json(to_json(d), "mem");
    EXPECT_EQ(to_json(back), to_json(d));
  }
  const DeviceProfile paper = load_device("paper");
  EXPECT_EQ(paper.linear_K()(0, 0), 1.1804);  // the published K
  EXPECT_EQ(paper.gyro.lsb_per_dps, 131);
  test::expect_error([] { load_device("mpu9999"); }, {"mpu9999", "paper", "mpu6050"});
  Json bad = to_json(paper);
  bad["gyro"]["internal_rate_hz"] = 250;
  test::expect_error([&] { profile_from_json(bad, "dev.json"); },
                     {"dev.json", "gyro.internal_rate_hz", "whole multiple"});
}

}  // namespace
}  // namespace gyrocal
