// Numbers as gyrocal's text files write them: the shortest form that reads back exactly, the fast
// path for decimals of at most six fraction digits, and rounding to a resolution.
#include "gyrocal/core/number_text.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstring>

namespace gyrocal {

void append_number(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

namespace {

// "00" to "99": two digits a step.
constexpr std::array<char, 200> kDigitPairs = [] {
  std::array<char, 200> t{};
  for (int i = 0; i < 100; ++i) {
    t[static_cast<std::size_t>(2 * i)] = static_cast<char>('0' + i / 10);
    t[static_cast<std::size_t>(2 * i + 1)] = static_cast<char>('0' + i % 10);
  }
  return t;
}();

}  // namespace

char* write_millionths(char* p, long long n) {
  // Written backwards into text, which ends 24 bytes before its own end, then copied 24 bytes at
  // once (the longest: 16 digits, the point, the sign).
  char text[48];
  char* end = text + 24;
  char* pos = end;
  unsigned long long a = n < 0 ? static_cast<unsigned long long>(-n) : static_cast<unsigned long long>(n);
  unsigned long long whole = a / 1000000;
  unsigned fraction_digits = static_cast<unsigned>(a % 1000000);
  if (fraction_digits != 0) {
    // Six digits, then the trailing zeros cut.
    for (int k = 0; k < 3; ++k, fraction_digits /= 100) {
      pos -= 2;
      std::memcpy(pos, &kDigitPairs[2 * (fraction_digits % 100)], 2);
    }
    while (end[-1] == '0') --end;
    *--pos = '.';
  }
  while (whole >= 100) {
    pos -= 2;
    std::memcpy(pos, &kDigitPairs[2 * (whole % 100)], 2);
    whole /= 100;
  }
  if (whole >= 10) {
    pos -= 2;
    std::memcpy(pos, &kDigitPairs[2 * whole], 2);
  } else {
    *--pos = static_cast<char>('0' + whole);
  }
  if (n < 0) *--pos = '-';
  std::memcpy(p, pos, 24);
  return p + (end - pos);
}

double round_half_away(double v) {
  if (!(std::abs(v) < 4503599627370496.0)) return std::round(v);
  double whole = static_cast<double>(static_cast<long long>(v));
  const double fraction = v - whole;
  if (fraction >= 0.5)
    whole += 1.0;
  else if (fraction <= -0.5)
    whole -= 1.0;
  return whole;
}

char* write_csv_number(char* p, double value) {
  // n / 1e6 is the double nearest n millionths, so when it equals value the decimal digits of n
  // (with the point six places in) read back to value exactly.
  if (std::abs(value) < 9e9) {
    const auto n = static_cast<long long>(round_half_away(value * 1e6));
    if (static_cast<double>(n) / 1e6 == value && !(n == 0 && std::signbit(value))) return write_millionths(p, n);
  }
  const auto result = std::to_chars(p, p + kCsvNumberMax, value);
  return result.ptr;
}

void append_csv_number(std::string& out, double value) {
  char text[kCsvNumberMax];
  out.append(text, write_csv_number(text, value));
}

void append_rounded(std::string& out, double value, double resolution) {
  // Dividing by the reciprocal of a decimal resolution (1e6 for 1e-6) gives the double nearest
  // the rounded decimal, which to_chars prints in its short form.
  const double scale = 1.0 / resolution;
  double rounded = std::round(value * scale) / scale;
  if (rounded == 0.0) rounded = 0.0;  // no "-0"
  append_number(out, rounded);
}

void append_comment(std::string& out, std::string_view comment) {
  std::size_t start = 0;
  while (start < comment.size()) {
    std::size_t nl = comment.find('\n', start);
    if (nl == std::string_view::npos) nl = comment.size();
    out += "# ";
    out += comment.substr(start, nl - start);
    out += '\n';
    start = nl + 1;
  }
}

}  // namespace gyrocal
