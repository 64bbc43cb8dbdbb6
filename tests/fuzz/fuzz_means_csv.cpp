// The plateau-means reader.
#include "gyrocal/segment/plateau.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gyrocal::fuzz::expect_accept_or_refuse(
      [&] { gyrocal::parse_means(std::string(gyrocal::fuzz::text_of(data, size)), "fuzz-means.csv"); });
  return 0;
}
