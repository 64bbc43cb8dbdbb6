// The reproduce verb's table reader: the three CSVs of the paper, given as one input split at
// NUL bytes (Table 1, the published K, the validation runs).
#include "gyrocal/paper/reproduce.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  const std::string_view text = fuzz::text_of(data, size);
  const std::size_t a = text.find('\0');
  const std::size_t b = a == std::string_view::npos ? a : text.find('\0', a + 1);
  if (b == std::string_view::npos) return 0;
  fuzz::expect_accept_or_refuse(
      [&] { parse_paper_tables(text.substr(0, a), text.substr(a + 1, b - a - 1), text.substr(b + 1), "fuzz/"); });
  return 0;
}
