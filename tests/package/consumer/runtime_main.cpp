// Compensates one sample with a linear model through the installed header-only runtime alone.
#include <cmath>
#include <cstdio>

#include "gyrocal/runtime/runtime.hpp"

int main() {
  // b = (1, -2, 0.5) deg/s and K = diag(1.01, 0.99, 1): K^-1 - I = diag(1/1.01 - 1, 1/0.99 - 1, 0).
  const gyrocal::runtime::f64::linear_model m = {{1.0, -2.0, 0.5},
                                                 {1.0 / 1.01 - 1, 0, 0, 0, 1.0 / 0.99 - 1, 0, 0, 0, 0}};
  const double raw[3] = {1.0 + 1.01 * 100, -2.0 + 0.99 * -50, 0.5 + 7};
  double rate[3];
  const unsigned flags = gyrocal::runtime::f64::linear(&m, raw, rate);
  const double error = std::fabs(rate[0] - 100) + std::fabs(rate[1] + 50) + std::fabs(rate[2] - 7);
  std::printf("runtime: rate %.9f %.9f %.9f deg/s, flags %u\n", rate[0], rate[1], rate[2], flags);
  return flags == 0 && error < 1e-9 ? 0 : 1;
}
