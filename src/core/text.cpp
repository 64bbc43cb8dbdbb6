#include "gyrocal/core/text.hpp"

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdlib>

namespace gyrocal {

std::vector<std::string> split_list(std::string_view text, char separator) {
  std::vector<std::string> items;
  if (text.empty()) return items;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = text.find(separator, start);
    std::string_view item = text.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start);
    const std::size_t b = item.find_first_not_of(" \t");
    item = b == std::string_view::npos ? std::string_view() : item.substr(b, item.find_last_not_of(" \t") - b + 1);
    items.emplace_back(item);
    if (end == std::string_view::npos) return items;
    start = end + 1;
  }
}

std::optional<double> parse_finite(std::string_view text) {
  const char* first = text.data();
  const char* const end = text.data() + text.size();
  if (first < end && *first == '+') {
    ++first;
    if (first < end && (*first == '-' || *first == '+')) return std::nullopt;
  }
  if (first == end) return std::nullopt;
  double v = 0;
  const auto r = std::from_chars(first, end, v);
  if (r.ptr != end) return std::nullopt;
  if (r.ec == std::errc::result_out_of_range) {
    // from_chars reports underflow and overflow alike; strtod tells them apart and rounds.
    const std::string copy(first, end);
    errno = 0;
    v = std::strtod(copy.c_str(), nullptr);
    if (!std::isfinite(v) || std::abs(v) >= DBL_MIN) return std::nullopt;
    return v;
  }
  if (r.ec != std::errc() || !std::isfinite(v)) return std::nullopt;
  return v;
}

namespace {

// The length of the UTF-8 sequence at text[i] (2 to 4), or 0 when it is not one: an unexpected
// continuation byte, an overlong or surrogate form, a sequence cut short.
std::size_t utf8_length(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned lead = byte(i);
  const std::size_t n = lead >= 0xF0 && lead <= 0xF4 ? 4 : lead >= 0xE0 ? 3 : lead >= 0xC2 && lead < 0xE0 ? 2 : 0;
  if (n == 0 || i + n > text.size()) return 0;
  for (std::size_t k = 1; k < n; ++k)
    if ((byte(i + k) & 0xC0u) != 0x80u) return 0;
  const unsigned second = byte(i + 1);
  if ((lead == 0xE0 && second < 0xA0) || (lead == 0xED && second >= 0xA0) || (lead == 0xF0 && second < 0x90) ||
      (lead == 0xF4 && second >= 0x90))
    return 0;
  return n;
}

}  // namespace

std::string printable(std::string_view text, bool keep_newlines) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(text.size());
  const auto escape = [&](unsigned char c) {
    if (c == '\n')
      out += "\\n";
    else if (c == '\r')
      out += "\\r";
    else if (c == '\t')
      out += "\\t";
    else
      out += {'\\', 'x', kHex[c >> 4], kHex[c & 15u]};
  };
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if ((c >= 0x20 && c < 0x7f) || (keep_newlines && c == '\n')) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    if (c < 0x80) {
      escape(c);
      ++i;
      continue;
    }
    const std::size_t n = utf8_length(text, i);
    const bool c1 = n == 2 && c == 0xC2 && static_cast<unsigned char>(text[i + 1]) < 0xA0;
    if (n == 0 || c1) {
      for (std::size_t k = 0; k < std::max<std::size_t>(n, 1); ++k) escape(static_cast<unsigned char>(text[i + k]));
      i += std::max<std::size_t>(n, 1);
      continue;
    }
    out.append(text, i, n);
    i += n;
  }
  return out;
}

std::string clipped(std::string_view text, std::size_t max_bytes) {
  if (text.size() <= max_bytes) return printable(text);
  return printable(text.substr(0, max_bytes)) + "...";
}

std::string_view without_bom(std::string_view text) { return text.starts_with("\xef\xbb\xbf") ? text.substr(3) : text; }

}  // namespace gyrocal
