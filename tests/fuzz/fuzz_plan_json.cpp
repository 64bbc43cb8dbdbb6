// The plan reader; a plan it accepts has a timeline (the simulator's and segmenter's view of it).
#include "gyrocal/core/json.hpp"
#include "gyrocal/plan/plan.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const std::string source = "fuzz-plan.json";
    const RatePlan plan = with_json_errors(
        source, [&] { return plan_from_json(parse_json(std::string(fuzz::text_of(data, size)), source), source); });
    const std::vector<PlanPhase> phases = plan_timeline(plan);
    if (phases.empty()) std::abort();
    // What was read writes back and reads again.
    plan_from_json(to_json(plan), source);
  });
  return 0;
}
