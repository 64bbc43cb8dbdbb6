// gyrocal convert: any log gyrocal reads (CSV, PX4 ULog, ArduPilot DataFlash, ROS 1 bag, rosbag2)
// as gyrocal's CSV, streamed in constant memory.
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_convert(CLI::App& app) {
  struct Flags {
    std::string log, out;
    LogSourceFlags source;
    double lsb_per_dps = 0, accel_lsb_per_g = 0;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Write one gyro stream of a log as gyrocal's CSV (t in s, gx,gy,gz in deg/s, ax,ay,az in m/s^2, temp in deg "
      "C): from a PX4 ULog, an ArduPilot DataFlash log, a ROS 1 bag, a rosbag2 bag (.db3, .mcap or its folder) or "
      "a CSV");
  cmd->add_option("--log", f->log, "The log to read (its format is told by its first bytes)")->required();
  cmd->add_option("--out", f->out, "The CSV log to write")->required();
  add_log_source_flags(cmd, f->source);
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps,
                  "A CSV log's gx,gy,gz are raw counts with this sensitivity, LSB/(deg/s)")
      ->check(positive_finite());
  cmd->add_option("--accel-lsb-per-g", f->accel_lsb_per_g,
                  "A CSV log's ax,ay,az are raw counts with this sensitivity, LSB/g")
      ->check(positive_finite());
  cmd->callback([f] {
    check_paths({f->log}, {f->out});
    LogReader reader(f->log, log_read_options(f->source, f->lsb_per_dps, f->accel_lsb_per_g));
    const LogFormat format = reader.format();
    std::string comment = fmt::format("gyrocal convert: {} ({})", f->log, log_format_name(format));
    if (!f->source.topic.empty()) comment += ", topic " + f->source.topic;
    if (f->source.instance >= 0) comment += fmt::format(", instance {}", f->source.instance);
    LogWriter writer(f->out, reader.names(), comment);
    Progress progress("convert");
    RateLog block;
    double first_t = 0, last_t = 0;
    while (reader.next(block)) {
      if (writer.rows() == 0 && block.rows() > 0) first_t = block.t_s().front();
      if (block.rows() > 0) last_t = block.t_s().back();
      writer.write(block);
      if (reader.file_size() > 0)
        progress.update(static_cast<double>(reader.bytes_read()) / static_cast<double>(reader.file_size()));
    }
    if (writer.rows() == 0) throw_at(f->log, 0, "no samples to convert");
    writer.commit();
    progress.finish();
    const double span_s = last_t - first_t;
    fmt::print(summary(), "{}: {} rows ({}) from {} ({}), {:.3f} s{}\n", f->out, writer.rows(),
               fmt::join(reader.names(), ","), f->log, log_format_name(format), span_s,
               writer.rows() > 1 && span_s > 0
                   ? fmt::format(", {:.4g} Hz on average", static_cast<double>(writer.rows() - 1) / span_s)
                   : std::string());
  });
}

}  // namespace gyrocal::cli
