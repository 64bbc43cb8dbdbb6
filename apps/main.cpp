// gyrocal: MEMS gyroscope calibration and compensation, from rate-table experiments or hand-held
// sessions, on logs of every common logger.
// Exit status: 0 done, 1 bad data or a failed computation, 2 bad usage.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/signals.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/version.hpp"

#include "common.hpp"

int main(int argc, char** argv) {
  gyrocal::install_output_cleanup_on_signals();
  gyrocal::cli::set_command_line(argc, argv);
  CLI::App app{
      "gyrocal: calibrate and compensate MEMS gyroscopes: from rate-table experiments (plan, segment, fit), or\n"
      "without a table from a hand-held session with the accelerometer (plan --procedure, fit --procedure); noise\n"
      "by Allan deviation (allan), figures of merit (metrics), models for firmware and flight stacks (export).\n"
      "Logs: gyrocal's CSV, PX4 ULog, ArduPilot DataFlash, ROS 1 bags, rosbag2 (sqlite3, MCAP), told by their\n"
      "first bytes (convert writes any of them as CSV).\n"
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
  gyrocal::cli::add_compare_procedures(app);
  gyrocal::cli::add_metrics(app);
  gyrocal::cli::add_allan(app);
  gyrocal::cli::add_export(app);
  gyrocal::cli::add_convert(app);
  gyrocal::cli::add_stats(app);
  gyrocal::cli::add_record(app);
  gyrocal::cli::add_guide(app);
  gyrocal::cli::add_report(app);
  gyrocal::cli::add_batch(app);
  gyrocal::cli::add_demo(app);
  gyrocal::cli::add_reproduce(app);
  // Every file a verb writes moves into place when the verb has finished: all of them or none.
  int status = 0;
  // Results already printed are flushed first, so that the message comes after them.
  const auto error = [&status](const char* message, int code) {
    std::fflush(stdout);
    std::fprintf(stderr, "gyrocal: error: %s\n", gyrocal::printable(message, true).c_str());
    status = code;
  };
  try {
    gyrocal::OutputBatch outputs;
    app.parse(argc, argv);
    outputs.commit();
  } catch (const CLI::ParseError& e) {
    std::fflush(stdout);
    status = app.exit(e) == 0 ? 0 : 2;
  } catch (const gyrocal::Error& e) {
    error(e.what(), e.kind() == gyrocal::ErrorKind::usage ? 2 : 1);
  } catch (const std::bad_alloc&) {
    error("out of memory", 1);
  } catch (const std::exception& e) {
    error(e.what(), 1);
  }
  // Results printed to standard output count as output: a failed write is a failed run.
  if (std::fflush(stdout) != 0 || std::ferror(stdout))
    error((std::string("standard output: write failed: ") + std::strerror(errno)).c_str(), status == 0 ? 1 : status);
  return status;
}
