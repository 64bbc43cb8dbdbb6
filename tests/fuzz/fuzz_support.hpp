// What every fuzz target shares: the input as text, and the rule that a reader may refuse an
// input only with gyrocal::Error. Any other exception escapes the target, and libFuzzer reports it
// as a crash, as it does a sanitizer report, a leak or an input that takes more than 1 s.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <unistd.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/models/model.hpp"

namespace gyrocal::fuzz {

inline std::string_view text_of(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Writes bytes to the target's own file in /tmp (one per process, named by kind), for the readers
// that take a path; returns the path. Aborts when the file cannot be written.
inline const std::string& input_file(const std::string& kind, std::string_view bytes) {
  static const std::string path = "/tmp/gyrocal-fuzz-" + kind + "-" + std::to_string(::getpid());
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) std::abort();
  std::fclose(f);
  return path;
}

// The model a fuzz input holds, read as a model file would be (throws Error when refused).
inline std::unique_ptr<Model> model_of(const std::uint8_t* data, std::size_t size) {
  const std::string source = "fuzz-model.json";
  return model_from_json(parse_json(std::string(text_of(data, size)), source), source);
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
