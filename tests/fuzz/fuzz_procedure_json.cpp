// The hand-held procedure reader and the --parts reader's checks: a procedure it accepts writes
// back, reads again and explains itself; it never crashes on hostile text.
#include <cmath>
#include <cstdlib>

#include "gyrocal/core/json.hpp"
#include "gyrocal/plan/procedure.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const std::string source = "fuzz-procedure.json";
    const Procedure p = with_json_errors(source, [&] {
      return procedure_from_json(parse_json(std::string(fuzz::text_of(data, size)), source), source);
    });
    if (!std::isfinite(p.duration_s()) || p.steps.empty()) std::abort();
    const Procedure back = procedure_from_json(to_json(p), source);
    if (back.steps.size() != p.steps.size()) std::abort();
    (void)procedure_instructions(p);
  });
  return 0;
}
