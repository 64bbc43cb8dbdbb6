// The thermal part of the model reader: a thermal model it accepts removes its offset from a few
// blocks of samples at any temperature (clamped, through its lag) without crashing, every offset
// finite over its range, and writes back to a document the reader accepts again.
#include <Eigen/Core>
#include <cmath>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/models/thermal.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const std::unique_ptr<Model> model = fuzz::model_of(data, size);
    const ThermalCorrection* c = model->thermal_correction();
    if (c == nullptr) return;
    double t[6] = {0, 0.01, 0.02, 5, 5.01, 1e6};
    double temp[6] = {-300, c->tmin_c, 0.5 * (c->tmin_c + c->tmax_c), c->tmax_c, 1e300, -1e300};
    double g[3][6] = {};
    double* gp[3] = {g[0], g[1], g[2]};
    ThermalState state;
    remove_thermal_offset(*c, t, temp, gp, 3, state);
    double* rest[3] = {g[0] + 3, g[1] + 3, g[2] + 3};
    remove_thermal_offset(*c, t + 3, temp + 3, rest, 3, state);
    for (const auto& axis : g)
      for (double v : axis)
        if (!std::isfinite(v)) throw Error("unreachable: a thermal model read gives a non-finite offset");
    (void)state.clamp_warning(*c, "fuzz");
    model_from_json(model->to_json(), "fuzz-model.json");  // must not throw: what was read writes back
  });
  return 0;
}
