// Reading the IMU stream of each binary log format against reading a CSV of the same samples:
// wall time, samples/s and bytes/s, best of RUNS, streaming (LogReader, constant memory) and whole
// (read_log). The files are written once into DIR by the test writers (tests/support/): a ULog
// with sensor_gyro at 1 kHz between two sensor_combined messages per sample, the same samples as
// gyrocal CSV, a ROS 1 bag with lz4 chunks, an MCAP with zstd chunks, a rosbag2 sqlite3 database
// and a DataFlash log with two IMU instances.
//   gyrocal_binlog_bench DIR [SAMPLES] [RUNS]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"

#include "support/log_writers.hpp"

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: gyrocal_binlog_bench DIR [SAMPLES] [RUNS]\n");
    return 2;
  }
  const fs::path dir = argv[1];
  const std::size_t n = argc > 2 ? std::stoul(argv[2]) : 3000000;
  const int runs = argc > 3 ? std::atoi(argv[3]) : 3;
  fs::create_directories(dir);
  const std::string tag = std::to_string(n);
  auto file = [&](const std::string& ext) { return (dir / ("imu-" + tag + "." + ext)).string(); };
  try {
    if (!fs::exists(file("csv"))) {
      std::fprintf(stderr, "writing %zu samples in each format to %s\n", n, dir.c_str());
      const auto samples = gyrocal::test::imu_samples(n, 1000);
      auto save = [](const std::string& path, const std::string& bytes) {
        std::ofstream(path, std::ios::binary) << bytes;
      };
      save(file("ulg"), gyrocal::test::ulog_file(samples));
      save(file("bin"), gyrocal::test::dataflash_file(samples, 2, true));
      gyrocal::test::BagOptions bag;
      bag.compression = "lz4";
      bag.per_chunk = 2000;
      save(file("bag"), gyrocal::test::rosbag1_file(samples, bag));
      gyrocal::test::McapOptions mcap;
      mcap.compression = "zstd";
      mcap.per_chunk = 2000;
      save(file("mcap"), gyrocal::test::mcap_file(samples, mcap));
      gyrocal::test::write_rosbag2_db(file("db3"), samples);
      // The CSV holds the ULog's samples exactly as gyrocal reads them.
      gyrocal::write_log(file("csv"), gyrocal::read_log(file("ulg")));
    }
    fmt::print("{:<26} {:>10} {:>9} {:>12} {:>12} {:>11} {:>11}\n", "file", "samples", "MB", "stream s", "stream Ms/s",
               "stream MB/s", "whole s");
    for (const char* ext : {"csv", "ulg", "bin", "bag", "mcap", "db3"}) {
      const std::string path = file(ext);
      {
        std::ifstream in(path, std::ios::binary);  // into the page cache, for every reader alike
        std::vector<char> buf(1 << 20);
        while (in.read(buf.data(), static_cast<std::streamsize>(buf.size())) || in.gcount() > 0) {
        }
      }
      double stream = 1e30, whole = 1e30;
      std::size_t rows = 0;
      for (int k = 0; k < runs; ++k) {
        const auto t0 = Clock::now();
        gyrocal::LogReader reader(path);
        gyrocal::RateLog block;
        std::size_t r = 0;
        while (reader.next(block)) r += block.rows();
        stream = std::min(stream, std::chrono::duration<double>(Clock::now() - t0).count());
        rows = r;
      }
      for (int k = 0; k < runs; ++k) {
        const auto t0 = Clock::now();
        const gyrocal::RateLog log = gyrocal::read_log(path);
        whole = std::min(whole, std::chrono::duration<double>(Clock::now() - t0).count());
      }
      const double mb = static_cast<double>(fs::file_size(path)) / 1e6;
      fmt::print("{:<26} {:>10} {:>9.1f} {:>12.3f} {:>12.2f} {:>11.0f} {:>11.3f}\n", fs::path(path).filename().string(),
                 rows, mb, stream, static_cast<double>(rows) / stream / 1e6, mb / stream, whole);
    }
  } catch (const gyrocal::Error& e) {
    std::fprintf(stderr, "gyrocal_binlog_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
