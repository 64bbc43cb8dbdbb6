// gyrocal report on any JSON: the bytes, parsed by gyrocal's JSON reader, given as a model and as
// the validation, comparison, Allan and metrics files at once. The page is written or the input
// refused with an Error, never a crash, an escaped exception of the JSON library, or a page that
// is not whole (its closing tag) or holds a non-number where a plot's coordinates go.
#include <cstdlib>
#include <string>

#include "gyrocal/report/calibration_report.hpp"

#include "fuzz_support.hpp"

// NOLINTNEXTLINE(readability-identifier-naming): the entry point libFuzzer calls
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace gyrocal;
  fuzz::expect_accept_or_refuse([&] {
    const Json doc = parse_json(std::string(fuzz::text_of(data, size)), "fuzz.json");
    PlateauTable means;
    Plateau p;
    p.rate_dps = 10;
    p.n = 100;
    p.raw_dps = Eigen::Vector3d(10.1, 0.1, -0.1);
    p.true_dps = Eigen::Vector3d(10, 0, 0);
    means.rows = {p};
    ReportInput in;
    in.models.emplace_back("fuzz.json", doc);
    in.means = &means;
    in.validation = &doc;
    in.compare = &doc;
    in.allan = &doc;
    in.metrics = &doc;
    const std::string page = calibration_report(in, "Written now.");
    if (!page.ends_with("</body></html>\n")) std::abort();
    if (page.find("nan") != std::string::npos && page.find("\"nan") != std::string::npos) std::abort();
  });
  return 0;
}
