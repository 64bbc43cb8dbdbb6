// Seeds of the binary log fuzz targets: small files of each format, in every variant the writers
// make, into the folders tests/fuzz/run.sh gives (SEEDS/fuzz_ulog/, SEEDS/fuzz_mcap/, ...).
#include <filesystem>
#include <fstream>
#include <string>

#include "../support/log_writers.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace gyrocal::test;
  if (argc != 2) return 2;
  const fs::path seeds = argv[1];
  auto put_file = [&](const std::string& target, const std::string& name, const std::string& bytes) {
    fs::create_directories(seeds / target);
    std::ofstream(seeds / target / name, std::ios::binary) << bytes;
  };
  const auto s = imu_samples(24);
  ULogOptions u;
  put_file("fuzz_ulog", "plain.ulg", ulog_file(s, u));
  u.instances = 2;
  u.appended = true;
  put_file("fuzz_ulog", "appended.ulg", ulog_file(s, u));
  u.instances = 1;
  u.fifo = true;
  put_file("fuzz_ulog", "fifo.ulg", ulog_file(s, u));
  put_file("fuzz_dataflash", "imu.bin", dataflash_file(s, 2, true));
  put_file("fuzz_dataflash", "nounits.bin", dataflash_file(s, 1, false));
  for (const char* c : {"none", "bz2", "lz4"})
    for (bool index : {true, false}) {
      BagOptions o;
      o.compression = c;
      o.index = index;
      o.per_chunk = 8;
      put_file("fuzz_rosbag1", std::string(c) + (index ? "" : "-noindex") + ".bag", rosbag1_file(s, o));
    }
  for (const char* c : {"", "lz4", "zstd"})
    for (bool summary : {true, false}) {
      McapOptions o;
      o.compression = c;
      o.summary = summary;
      o.big_endian = !summary;
      o.per_chunk = 8;
      put_file("fuzz_mcap", std::string(*c ? c : "none") + (summary ? "" : "-nosummary") + ".mcap", mcap_file(s, o));
    }
  fs::create_directories(seeds / "fuzz_rosbag2_sqlite3");
  write_rosbag2_db((seeds / "fuzz_rosbag2_sqlite3" / "bag.db3").string(), imu_samples(6));
  return 0;
}
