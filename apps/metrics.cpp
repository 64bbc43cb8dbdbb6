#include "gyrocal/evaluate/metrics.hpp"

#include <fmt/format.h>

#include "gyrocal/core/json.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_metrics(CLI::App& app) {
  struct Flags {
    std::string means, log, json;
    LogSourceFlags source;
    double lsb_per_dps = 0, resolution_base_dps = 0;
    MetricsOptions options;  // --criterion and --resolution-max-step-dps, with their defaults
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "metrics",
      "Figures of merit per axis from plateau means (IEEE Std 952 / 1431 rate-test data reduction): scale "
      "factor, nonlinearity, asymmetry, bias, cross-axis sensitivity, threshold, resolution, bias stability");
  cmd->add_option("--means", f->means, "Plateau-means file (CSV) from gyrocal segment")->required();
  cmd->add_option("--log", f->log, "The log the means came from: gives the bias stability (10 s and 100 s averages)");
  add_log_source_flags(cmd, f->source);
  cmd->add_option("--json", f->json, "Write the figures as JSON: one object per axis (x, y, z), names with units");
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps,
                  "Read the log's gx,gy,gz as raw counts with this sensitivity, LSB/(deg/s)")
      ->check(positive_finite());
  cmd->add_option("--criterion", f->options.criterion,
                  "Fraction of the expected output that counts as sensed, for threshold and resolution")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 0.99));
  auto* base =
      cmd->add_option("--resolution-base-dps", f->resolution_base_dps,
                      "Base rate of the resolution test, deg/s (default: the rate repeated most, if 3 times or more)")
          ->check(finite_number());
  cmd->add_option("--resolution-max-step-dps", f->options.resolution_max_step_dps,
                  "Increments above the base up to this are resolution steps, deg/s")
      ->capture_default_str()
      ->check(positive_finite());
  cmd->callback([f, base] {
    check_paths({f->means, f->log}, {f->json});
    const PlateauTable means = read_means(f->means);
    RateLog log;
    if (!f->log.empty()) {
      LogReadOptions read = log_read_options(f->source, f->lsb_per_dps);
      Progress progress("read " + f->log);
      read.progress = progress.callback();
      log = read_log(f->log, read);
      progress.finish();
    }
    MetricsOptions o = f->options;
    if (base->count() > 0) o.resolution_base_dps = f->resolution_base_dps;
    const Metrics m = compute_metrics(means, f->log.empty() ? nullptr : &log, o);
    if (!f->json.empty()) write_json_file(f->json, metrics_to_json(m));
    fmt::print(summary(), "{}: {} plateaus\n\n{}", f->means, means.rows.size(), metrics_table(m));
  });
}

}  // namespace gyrocal::cli
