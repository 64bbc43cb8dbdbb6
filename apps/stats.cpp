// gyrocal stats: each axis' mean, SD, extremes and the temperature of a static log, or of each rest.
#include <fmt/format.h>

#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/log_stats.hpp"

#include "common.hpp"

namespace gyrocal::cli {

void add_stats(CLI::App& app) {
  struct Flags {
    std::string log, json;
    LogSourceFlags source;
    StaticFlags detect;
    double lsb_per_dps = 0;
    bool rests = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "stats",
      "Mean, SD, min and max of each axis of a log (the bias of a gyro at rest: deg/s; ax,ay,az in m/s^2; temp in "
      "deg C), over the whole log or over each rest the detector finds (--rests)");
  cmd->add_option("--log", f->log, "The log: CSV, ULog, DataFlash or a ROS bag")->required();
  cmd->add_option("--json", f->json, "Also write the statistics as JSON (gyrocal.stats/1)");
  cmd->add_flag("--rests", f->rests,
                "Each rest of a hand-held session, found by the static detector (the log is read whole)");
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps, "Read gx,gy,gz as raw counts with this sensitivity, LSB/(deg/s)")
      ->check(positive_finite());
  add_log_source_flags(cmd, f->source);
  add_static_flags(cmd, f->detect);
  cmd->callback([f] {
    check_paths({f->log}, {f->json});
    f->detect.options.validate();
    const LogReadOptions read = log_read_options(f->source, f->lsb_per_dps, f->detect.accel_lsb_per_g);
    // Streamed in constant memory; with --rests the log is read whole, once.
    std::vector<RestStats> rests;
    LogStats st;
    if (f->rests) {
      const RateLog log = read_log(f->log, read);
      st = log_stats(log);
      rests = rest_stats(log, f->detect.options);
    } else {
      st = log_stats(f->log, read);
    }
    if (!f->json.empty()) write_json_file(f->json, log_stats_json(st, f->rests ? &rests : nullptr));
    fmt::print(summary(), "{}", log_stats_table(st));
    if (f->rests) fmt::print(summary(), "\n{}", rest_stats_table(rests));
  });
}

}  // namespace gyrocal::cli
