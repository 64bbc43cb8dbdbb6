// What every fuzz target shares: the input as text, and the rule that a reader may refuse an
// input only with gyrocal::Error. Any other exception escapes the target, and libFuzzer reports it
// as a crash, as it does a sanitizer report, a leak or an input that takes more than 1 s.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "gyrocal/core/error.hpp"

namespace gyrocal::fuzz {

inline std::string_view text_of(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Runs read(); a gyrocal::Error (the input refused with a message) is the expected way to fail.
template <class Read>
void expect_accept_or_refuse(Read read) {
  try {
    read();
  } catch (const Error&) {
  }
}

}  // namespace gyrocal::fuzz
