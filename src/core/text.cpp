#include "gyrocal/core/text.hpp"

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

std::string clipped(std::string_view text, std::size_t max_bytes) {
  if (text.size() <= max_bytes) return std::string(text);
  return std::string(text.substr(0, max_bytes)) + "...";
}

std::string_view without_bom(std::string_view text) { return text.starts_with("\xef\xbb\xbf") ? text.substr(3) : text; }

}  // namespace gyrocal
