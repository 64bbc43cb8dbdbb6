// Every model type's reader: a model it accepts compensates without crashing, and writes back to a
// document the reader accepts again.
#include <Eigen/Core>

#include "gyrocal/core/json.hpp"
#include "gyrocal/models/model.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const std::unique_ptr<Model> model = fuzz::model_of(data, size);
    for (double r : {-300.0, -1.0, 0.0, 0.5, 75.0}) (void)model->rate_dps(Eigen::Vector3d(r, -0.5 * r, 0.25 * r));
    double in[3][4] = {{0, 1, -2, 100}, {0, -1, 3, -100}, {0, 2, 0.1, 50}};
    double out[3][4];
    const double* ip[3] = {in[0], in[1], in[2]};
    double* op[3] = {out[0], out[1], out[2]};
    model->rate_dps_batch(ip, op, 4);
    model_from_json(model->to_json(), "fuzz-model.json");  // must not throw: what was read writes back
  });
  return 0;
}
