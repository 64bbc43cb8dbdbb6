// Wall time of reading one log file with gyrocal: the whole-file parallel reader and the
// streaming reader, best of N runs. bench/compare_read.sh runs it beside pandas.read_csv.
//   gyrocal_read_bench FILE [RUNS] [THREADS]
#include <chrono>
#include <cstdio>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: gyrocal_read_bench FILE [RUNS]\n");
    return 2;
  }
  const int runs = argc > 2 ? std::atoi(argv[2]) : 3;
  gyrocal::LogReadOptions options;
  options.threads = argc > 3 ? static_cast<unsigned>(std::atoi(argv[3])) : 0;
  using Clock = std::chrono::steady_clock;
  try {
    double best_whole = 1e30, best_stream = 1e30;
    std::size_t rows = 0;
    for (int k = 0; k < runs; ++k) {
      auto t0 = Clock::now();
      const gyrocal::RateLog log = gyrocal::read_log(argv[1], options);
      best_whole = std::min(best_whole, std::chrono::duration<double>(Clock::now() - t0).count());
      rows = log.rows();
    }
    for (int k = 0; k < runs; ++k) {
      auto t0 = Clock::now();
      gyrocal::LogReader reader(argv[1]);
      gyrocal::RateLog block;
      std::size_t n = 0;
      while (reader.next(block)) n += block.rows();
      best_stream = std::min(best_stream, std::chrono::duration<double>(Clock::now() - t0).count());
      if (n != rows) throw gyrocal::Error("streaming reader row count differs");
    }
    fmt::print("rows {}\nread_log_s {:.3f}\nstream_read_s {:.3f}\n", rows, best_whole, best_stream);
  } catch (const gyrocal::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
