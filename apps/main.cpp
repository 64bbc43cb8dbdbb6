// gyrocal: MEMS gyroscope calibration and compensation from rate-table experiments.
// Exit status: 0 done, 1 bad data or a failed computation, 2 bad usage.
#include <cstdio>
#include <exception>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/version.hpp"

#include "common.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "gyrocal: calibrate and compensate MEMS gyroscopes from rate-table experiments.\n"
      "Rates are deg/s and times s everywhere. Exit status: 0 done, 1 bad data, 2 bad usage."};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("gyrocal ") + gyrocal::kVersion);
  gyrocal::cli::add_plan(app);
  gyrocal::cli::add_simulate(app);
  gyrocal::cli::add_segment(app);
  gyrocal::cli::add_fit(app);
  gyrocal::cli::add_validate(app);
  gyrocal::cli::add_compensate(app);
  gyrocal::cli::add_compare(app);
  gyrocal::cli::add_metrics(app);
  gyrocal::cli::add_allan(app);
  gyrocal::cli::add_demo(app);
  gyrocal::cli::add_reproduce(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const gyrocal::Error& e) {
    std::fprintf(stderr, "gyrocal: error: %s\n", e.what());
    return e.kind() == gyrocal::ErrorKind::usage ? 2 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gyrocal: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
