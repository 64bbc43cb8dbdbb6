// The device-profile reader.
#include "gyrocal/core/json.hpp"
#include "gyrocal/sim/device.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const std::string source = "fuzz-device.json";
    with_json_errors(
        source, [&] { return profile_from_json(parse_json(std::string(fuzz::text_of(data, size)), source), source); });
  });
  return 0;
}
