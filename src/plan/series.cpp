#include "gyrocal/plan/series.hpp"

#include <cmath>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"

namespace gyrocal {

namespace {

constexpr EnumTable<Series, 4> kSeries{
    "preferred-number series",
    {{{Series::R5, "R5"}, {Series::R10, "R10"}, {Series::R20, "R20"}, {Series::R40, "R40"}}},
    true};

}  // namespace

Series parse_series(const std::string& name) { return kSeries.parse(name); }

std::string to_string(Series s) { return std::string(kSeries.name(s)); }

const std::vector<double>& series_decade(Series s) {
  // Rounded values of ISO 3 (GB/T 321), column "basic series, rounded".
  static const std::vector<double> r5 = {1.00, 1.60, 2.50, 4.00, 6.30};
  static const std::vector<double> r10 = {1.00, 1.25, 1.60, 2.00, 2.50, 3.15, 4.00, 5.00, 6.30, 8.00};
  static const std::vector<double> r20 = {1.00, 1.12, 1.25, 1.40, 1.60, 1.80, 2.00, 2.24, 2.50, 2.80,
                                          3.15, 3.55, 4.00, 4.50, 5.00, 5.60, 6.30, 7.10, 8.00, 9.00};
  static const std::vector<double> r40 = {1.00, 1.06, 1.12, 1.18, 1.25, 1.32, 1.40, 1.50, 1.60, 1.70,
                                          1.80, 1.90, 2.00, 2.12, 2.24, 2.36, 2.50, 2.65, 2.80, 3.00,
                                          3.15, 3.35, 3.55, 3.75, 4.00, 4.25, 4.50, 4.75, 5.00, 5.30,
                                          5.60, 6.00, 6.30, 6.70, 7.10, 7.50, 8.00, 8.50, 9.00, 9.50};
  switch (s) {
    case Series::R5:
      return r5;
    case Series::R10:
      return r10;
    case Series::R20:
      return r20;
    case Series::R40:
      return r40;
  }
  return r5;
}

std::vector<double> series_values(Series s, double min_value, double max_value) {
  if (!(min_value > 0) || !(max_value >= min_value)) throw_usage("the series needs 0 < minimum <= maximum");
  std::vector<double> out;
  const int first_decade = static_cast<int>(std::floor(std::log10(min_value))) - 1;
  const int last_decade = static_cast<int>(std::floor(std::log10(max_value))) + 1;
  for (int d = first_decade; d <= last_decade; ++d) {
    for (double mantissa : series_decade(s)) {
      // Work in hundredths so the decimal value is exact before the final division.
      const double hundredths = std::round(mantissa * 100.0);
      const double value = d >= 2 ? hundredths * std::pow(10.0, d - 2) : hundredths / std::pow(10.0, 2 - d);
      const double tol = 1e-12 * value;
      if (value >= min_value - tol && value <= max_value + tol) out.push_back(value);
    }
  }
  if (out.empty() || std::abs(out.back() - max_value) > 1e-12 * max_value) out.push_back(max_value);
  return out;
}

}  // namespace gyrocal
