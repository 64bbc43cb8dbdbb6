#include "gyrocal/core/stats.hpp"

#include <algorithm>

namespace gyrocal {

double quantile_sorted(const std::vector<double>& sorted, double q) {
  const double h = q * static_cast<double>(sorted.size() - 1);
  const std::size_t k = static_cast<std::size_t>(std::floor(h));
  if (k + 1 >= sorted.size()) return sorted.back();
  return sorted[k] + (h - static_cast<double>(k)) * (sorted[k + 1] - sorted[k]);
}

double quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return quantile_sorted(values, q);
}

double upper_median(std::vector<double> values) {
  if (values.empty()) return 0;
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

Regression regress(const std::vector<double>& t, const std::vector<double>& y) {
  Regression g;
  g.n = t.size();
  if (t.size() < 2) return g;
  double mt = 0, my = 0;
  for (std::size_t i = 0; i < t.size(); ++i) mt += t[i], my += y[i];
  mt /= static_cast<double>(t.size());
  my /= static_cast<double>(t.size());
  double stt = 0, syy = 0, sty = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    stt += (t[i] - mt) * (t[i] - mt);
    syy += (y[i] - my) * (y[i] - my);
    sty += (t[i] - mt) * (y[i] - my);
  }
  g.slope = stt > 0 ? sty / stt : 0;
  g.offset = my - g.slope * mt;
  g.r = stt > 0 && syy > 0 ? sty / std::sqrt(stt * syy) : 0;
  return g;
}

Regression RunningRegression::result() const {
  Regression g;
  g.n = n;
  if (n < 2) return g;
  g.slope = stt > 0 ? sty / stt : 0;
  g.offset = mean_y - g.slope * mean_t;
  g.r = stt > 0 && syy > 0 ? sty / std::sqrt(stt * syy) : 0;
  return g;
}

}  // namespace gyrocal
