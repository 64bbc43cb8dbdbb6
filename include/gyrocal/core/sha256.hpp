// SHA-256 (NIST FIPS 180-4, "Secure Hash Standard", 2015, section 6.2), for the provenance of
// exported models: a firmware header names the exact model file it was made from.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace gyrocal {

class Sha256 {
 public:
  Sha256();
  void update(std::string_view bytes);
  std::array<std::uint8_t, 32> digest();  // ends the hash; update may not follow
  std::string hex_digest();               // 64 lower-case hex digits

 private:
  void block(const std::uint8_t* p);
  std::array<std::uint32_t, 8> h_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t used_ = 0;
  std::uint64_t length_bytes_ = 0;
};

std::string sha256_hex(std::string_view bytes);

}  // namespace gyrocal
