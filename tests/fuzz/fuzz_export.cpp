// The exporter on every model the readers accept: each numeric form is either built or refused
// with an Error, evaluates its inputs without undefined behaviour (the sanitizers watch the
// fixed-point arithmetic), and the C header is written or refused, never half made.
#include <Eigen/Core>

#include "gyrocal/core/json.hpp"
#include "gyrocal/deploy/export.hpp"
#include "gyrocal/models/model.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const std::unique_ptr<Model> model = fuzz::model_of(data, size);
    for (Numeric n : {Numeric::f64, Numeric::f32, Numeric::q31}) {
      ExportOptions o;
      o.numeric = n;
      o.lsb_per_dps = 131;
      o.test_inputs = 16;
      fuzz::expect_accept_or_refuse([&] {
        const auto form = make_compensator(*model, o);
        for (double r : {-300.0, -1.0, 0.0, 0.5, 75.0, 1e30}) {
          const double in[3] = {r, -0.5 * r, 0.25 * r};
          double out[3];
          std::int32_t q[3];
          const std::int16_t c[3] = {to_counts(in[0], 131), to_counts(in[1], 131), to_counts(in[2], 131)};
          if (n == Numeric::q31)
            (void)form->evaluate_q(c, q);
          else
            (void)form->evaluate(in, out);
        }
      });
      fuzz::expect_accept_or_refuse([&] { (void)export_c_header(*model, o); });
    }
    ExportOptions few;
    few.test_inputs = 16;  // as for the headers: a model whose inverse iterates long stays within the time limit
    for (FlightStack stack : {FlightStack::px4, FlightStack::ardupilot})
      fuzz::expect_accept_or_refuse([&] { (void)export_parameters(*model, stack, few, "fuzz"); });
  });
  return 0;
}
