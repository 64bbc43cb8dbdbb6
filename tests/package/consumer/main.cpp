// Fits the linear model to a small simulated run through the installed library.
#include <cstdio>

#include "gyrocal/core/version.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

int main() {
  gyrocal::SeriesPlanOptions o;
  o.timing.hold_s = 10;
  const gyrocal::RatePlan plan = gyrocal::make_series_plan(o);
  const gyrocal::DeviceProfile device = gyrocal::load_device("mpu6050");
  const gyrocal::RateLog log = gyrocal::simulate(plan, device);
  const gyrocal::LinearModel m = gyrocal::fit_linear(gyrocal::segment(log, &plan).table);
  const double error = (m.K() - device.linear_K()).cwiseAbs().maxCoeff();
  std::printf("gyrocal %s: largest K error %.5f\n", gyrocal::kVersion, error);
  return error < 0.02 ? 0 : 1;
}
