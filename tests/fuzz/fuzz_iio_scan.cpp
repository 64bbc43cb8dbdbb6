// The Linux IIO reader (acquire/iio.hpp): a device folder whose scan types are the input's first
// four lines (the gyro's x, y, z and the timestamp's), and the rest of the input as scans. A layout
// is read or refused with an Error; every scan decodes without undefined behaviour.
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <unistd.h>

#include "gyrocal/acquire/iio.hpp"
#include "gyrocal/core/error.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  namespace fs = std::filesystem;
  static const fs::path dir = fs::temp_directory_path() / ("gyrocal-fuzz-iio-" + std::to_string(::getpid()));
  fs::create_directories(dir / "scan_elements");
  std::string_view text = fuzz::text_of(data, size);
  const char* names[] = {"anglvel_x", "anglvel_y", "anglvel_z", "timestamp"};
  for (int k = 0; k < 4; ++k) {
    const std::size_t nl = text.find('\n');
    const std::string_view type = text.substr(0, nl);
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    const std::string c = names[k];
    std::ofstream(dir / "scan_elements" / ("in_" + c + "_en")) << "1\n";
    std::ofstream(dir / "scan_elements" / ("in_" + c + "_index")) << k << "\n";
    std::ofstream(dir / "scan_elements" / ("in_" + c + "_type")) << type << "\n";
  }
  std::ofstream(dir / "in_anglvel_scale") << "0.001\n";
  fuzz::expect_accept_or_refuse([&] {
    const IioLayout layout = read_iio_layout(dir.string(), false);
    if (layout.scan_bytes == 0 || layout.scan_bytes > 4096) std::abort();  // four channels of 8 bytes at most
    for (std::size_t at = 0; at + layout.scan_bytes <= text.size(); at += layout.scan_bytes)
      (void)decode_iio_scan(layout, reinterpret_cast<const unsigned char*>(text.data() + at));
  });
  return 0;
}
