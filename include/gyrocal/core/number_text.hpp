// Numbers in gyrocal's text files (CSV, parameter files, comments): the shortest decimal form that
// reads back to the same double, a fast path for decimals of at most six fraction digits, and
// rounding to a resolution. One form everywhere, so that a number written reads back exactly.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace gyrocal {

// Appends each line of comment as "# line\n", the comment lines that open gyrocal's CSV files
// (nothing for an empty comment; a final newline adds no empty line).
void append_comment(std::string& out, std::string_view comment);

// Appends the shortest decimal form of value that reads back exactly ("0.01", "-1.5e-09").
void append_number(std::string& out, double value);
// The same value, faster for the common case of a decimal with at most 6 fraction digits
// (printed from its integer count of millionths); any other value goes to append_number. Both
// read back to exactly the same double.
void append_csv_number(std::string& out, double value);
// round(v) half away from zero, as std::round, without its library call: exact for |v| < 2^52
// (v - trunc(v) is exact there; beyond, every double is whole), std::round beyond.
double round_half_away(double v);
// The same text written at p, which must have kCsvNumberMax bytes free; returns its end.
inline constexpr std::size_t kCsvNumberMax = 32;
char* write_csv_number(char* p, double value);
// n millionths as write_csv_number writes n / 1e6 (for |n| < 9e15): "-1.5" for -1500000, "0" for 0.
char* write_millionths(char* p, long long n);
// Appends value rounded to a multiple of resolution (for example 1e-6), in shortest form.
void append_rounded(std::string& out, double value, double resolution);

}  // namespace gyrocal
