// One binary log reader (chosen at build time by GYROCAL_FUZZ_FORMAT: ulog, dataflash, rosbag1,
// rosbag2_sqlite3, mcap), given the input as a file of its format whatever its first bytes. It must
// read it or refuse it with gyrocal::Error; every row it gives must have a time that increases and
// finite values, the reader's own promise.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

#include "gyrocal/log/log.hpp"

#include "../../src/log/binary_internal.hpp"
#include "fuzz_support.hpp"

// The build names the format and a second stream to ask for; these defaults let tools that read
// the file without the build's flags (clang-tidy) see a whole target.
#ifndef GYROCAL_FUZZ_FORMAT
#define GYROCAL_FUZZ_FORMAT ulog
#endif
#ifndef GYROCAL_FUZZ_SECOND_TOPIC
#define GYROCAL_FUZZ_SECOND_TOPIC "sensor_combined"
#endif

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  const std::string& path = fuzz::input_file("binary", fuzz::text_of(data, size));
  for (const char* topic : {"", GYROCAL_FUZZ_SECOND_TOPIC}) {
    LogReadOptions options;
    options.topic = topic;
    options.notice = [](const std::string&) {};
    fuzz::expect_accept_or_refuse([&] {
      auto stream = internal::open_imu_stream(path, LogFormat::GYROCAL_FUZZ_FORMAT, options);
      RateLog block;
      double last_t = -INFINITY;
      while (stream->next(block)) {
        if (block.names != stream->names() || block.columns.size() != block.names.size()) std::abort();
        for (std::size_t r = 0; r < block.rows(); ++r) {
          if (!(block.columns[0][r] > last_t)) std::abort();
          last_t = block.columns[0][r];
          for (const auto& c : block.columns)
            if (c.size() != block.rows() || !std::isfinite(c[r])) std::abort();
        }
      }
    });
  }
  std::remove(path.c_str());
  return 0;
}
