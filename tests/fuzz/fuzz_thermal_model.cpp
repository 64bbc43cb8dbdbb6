// The thermal part of the model reader: a thermal model it accepts removes its offset from a few
// blocks of samples at any temperature (clamped, through its lag) without crashing, every offset
// finite over its range, and writes back to a document the reader accepts again. Its C header's
// arithmetic in each numeric form (ThermalHeader) is built or refused, and evaluates any counts at
// any temperature, and its fixed-point lag any interval, without undefined behaviour.
#include <Eigen/Core>
#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/models/thermal.hpp"
#include "gyrocal/runtime/runtime.hpp"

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
        if (!std::isfinite(v)) std::abort();  // a crash for libFuzzer: an accepted model gives finite offsets
    (void)state.clamp_warning(*c, "fuzz");
    model_from_json(model->to_json(), "fuzz-model.json");  // must not throw: what was read writes back
    for (Numeric n : {Numeric::f32, Numeric::f64, Numeric::q31})
      fuzz::expect_accept_or_refuse([&] {
        ExportOptions o;
        o.numeric = n;
        o.lsb_per_dps = 131;
        const ThermalHeader header(*model, o);
        for (const std::int32_t tq : {INT32_MIN, -(1 << 22), 0, 1 << 21, INT32_MAX}) {
          const std::int16_t counts[3] = {INT16_MIN, 7, INT16_MAX};
          const double raw[3] = {-250, 0.5, 1e6};
          std::int32_t q[3];
          double out[3];
          if (n == Numeric::q31)
            (void)header.evaluate_q(counts, tq, q);
          else
            (void)header.evaluate(raw, tq / 65536.0, out);
        }
      });
    runtime::q31::q_thermal_model m{};
    m.lag_us = std::llround(std::clamp(c->lag_s, 0.0, 1e12) * 1e6);
    runtime::q31::q_thermal_lag lag{};
    for (const std::uint32_t dt_us : {0u, 1u, 10000u, 0xffffffffu}) {
      runtime::q31::q_thermal_lag_start(&m, &lag, INT32_MIN, dt_us);
      (void)runtime::q31::q_thermal_lag_update(&lag, INT32_MAX);
      (void)runtime::q31::q_thermal_lag_update(&lag, INT32_MIN);
    }
  });
  return 0;
}
