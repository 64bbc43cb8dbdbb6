#include "gyrocal/noise/allan.hpp"

#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/report/allan_plot.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_allan(CLI::App& app) {
  struct Flags {
    std::string log, json, plot, kalibr, report, gaps{kAllanGaps.name(AllanLogOptions{}.gaps)};
    LogSourceFlags source;
    double lsb_per_dps = 0;
    AllanLogOptions options;  // --taus, --confidence and --rate-hz, with their defaults
    bool plain = false, modified = false, strict = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "allan",
      "Allan deviation of a static log and the noise terms (IEEE Std 952) of each gyro axis, and of ax,ay,az "
      "(m/s^2) when the log has them");
  cmd->add_option("--log", f->log,
                  "Static log: CSV with t and gx,gy,gz in deg/s (ax,ay,az in m/s^2 optional), or a ULog, DataFlash "
                  "or ROS bag")
      ->required();
  cmd->add_option("--taus", f->options.taus, "Cluster times: octave, decade, all, or a number of taus per decade")
      ->capture_default_str();
  cmd->add_option("--json", f->json, "Write the curves and noise terms as JSON, keyed by column (gx, gy, gz, ...)");
  cmd->add_option("--report", f->report, "Write the HTML report: the curves, the fitted terms, the IEEE 952 table");
  cmd->add_option("--plot", f->plot,
                  "Write the log-log plot with intervals and the fitted model (PNG, through gnuplot)");
  cmd->add_option("--kalibr", f->kalibr, "Write the noise file camera-IMU calibration tools read (imu.yaml)");
  add_log_source_flags(cmd, f->source);
  cmd->get_option("--topic")->description(
      "A binary log's gyro stream (see gyrocal convert --help); a ROS bag's topic read is the noise file's rostopic");
  cmd->add_flag("--strict", f->strict,
                "Refuse to write the noise file when the log shows no random walk (by default it gets an upper "
                "bound, marked as one)");
  cmd->get_option("--rate-hz")
      ->description(
          "The sensor's sample rate, Hz: the sample index is the clock at it (default: the median interval; "
          "timestamps that jitter about it are the link's); refused when the median interval differs by more than "
          "1 %. A CSV without a t column gets its times from it");
  cmd->add_option("--gaps", f->gaps,
                  "A log with gaps (an interval of more than 1.5 nominal ones: samples lost): split (analyse every "
                  "unbroken stretch and pool them) or longest (the longest stretch alone)")
      ->capture_default_str();
  auto* plain = cmd->add_flag("--plain", f->plain, "Also the plain (non-overlapping) Allan deviation (or --modified)");
  auto* modified = cmd->add_flag("--modified", f->modified, "Also the modified Allan deviation (or --plain)");
  plain->excludes(modified);
  cmd->add_option("--confidence", f->options.allan.confidence, "Confidence of the intervals (0.683: 1 sigma)")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 0.999));
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps, "Read gx,gy,gz as raw counts with this sensitivity, LSB/(deg/s)")
      ->check(positive_finite());
  cmd->callback([f] {
    check_paths({f->log}, {f->json, f->kalibr, f->plot, f->report});
    if (f->plot == "-") throw_usage("--plot: a plot is written to a PNG file, not to standard output");
    AllanLogOptions options = f->options;
    if (f->plain) options.extra = AllanKind::plain;
    if (f->modified) options.extra = AllanKind::modified;
    options.read = log_read_options(f->source, f->lsb_per_dps);
    options.rate_hz = f->source.rate_hz;
    options.gaps = kAllanGaps.parse(f->gaps);
    options.validate();  // a bad --taus is a usage error before the log is read
    Progress progress("read " + f->log), compute("allan");
    options.read_progress = progress.callback();
    options.warn_now = [&](const std::string& warning) {
      progress.finish();
      print_warnings({warning});
    };
    options.compute_progress = [&](double done) {
      progress.finish();
      compute.update(done);
    };
    const AllanLog result = allan_of_log(f->log, options);
    progress.finish();
    compute.finish();
    const std::vector<AllanColumn>& columns = result.columns;
    // The noise file first: if the log cannot give its values, nothing is written.
    print_warnings(result.warnings);
    std::string yaml;
    std::vector<std::string> yaml_warnings;
    if (!f->kalibr.empty()) yaml = kalibr_imu_yaml(columns, result.ros_topic, f->strict, &yaml_warnings);
    print_warnings(yaml_warnings);
    if (!f->json.empty()) write_json_file(f->json, allan_to_json(columns));
    if (!f->report.empty()) {
      const Json allan = allan_to_json(columns);
      ReportInput in;
      in.title = "gyrocal Allan deviation report";
      in.allan = &allan;
      in.warnings = result.warnings;
      write_report(f->report, in, {f->log});
    }
    if (!f->kalibr.empty()) write_text_file(f->kalibr, yaml);
    if (!f->plot.empty()) {
      const std::string note = write_allan_plot(columns, f->plot);
      if (!note.empty()) warn(note);
    }
    const std::string stretches =
        result.stretches > 1 ? fmt::format(" in {} unbroken stretches, pooled (--gaps split)", result.stretches)
        : result.rows < result.rows_read ? fmt::format(" of {} read: the longest unbroken stretch (--gaps {})",
                                                       result.rows_read, to_string(result.gaps))
                                         : std::string();
    fmt::print(summary(), "{}: {} samples{} at {:g} Hz ({:.3g} h), {} taus\n  clock: {}\n\n{}", f->log, result.rows,
               stretches, 1.0 / result.tau0_s, static_cast<double>(result.rows) * result.tau0_s / kSecondsPerHour,
               result.taus, result.timing, allan_table(columns));
  });
}

}  // namespace gyrocal::cli
