// Preferred numbers (ISO 3 / GB/T 321): the rounded values of the R5, R10, R20 and R40 series.
//
// The series divide each decade geometrically into 5, 10, 20 or 40 steps; the standards give the
// rounded values used here (R5: 1.00 1.60 2.50 4.00 6.30). The source paper draws its rate points
// from R5.
#pragma once

#include <string>
#include <vector>

namespace gyrocal {

enum class Series { R5, R10, R20, R40 };

Series parse_series(const std::string& name);  // "R5", "r10", ...; throws a usage Error
std::string to_string(Series s);

// The rounded values in [1, 10) of one decade.
const std::vector<double>& series_decade(Series s);

// Every series value v with min_value <= v <= max_value, ascending, and max_value itself when it
// is not a series value (the cap). Values are exact decimals: 1.6 * 10 is 16, not 16.000000000000004.
std::vector<double> series_values(Series s, double min_value, double max_value);

}  // namespace gyrocal
