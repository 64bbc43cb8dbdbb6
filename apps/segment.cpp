#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/report/tables.hpp"

#include "common.hpp"

namespace gyrocal::cli {

void add_segment(CLI::App& app) {
  struct Flags {
    std::string log, out;
    SegmentFlags seg;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd =
      app.add_subcommand("segment", "Average each rate plateau of a log into plateau means (the paper's Table 1)");
  cmd->add_option("--log", f->log,
                  "Log file: CSV with t,gx,gy,gz and optionally wx,wy,wz, or a ULog, DataFlash or ROS bag")
      ->required();
  cmd->add_option("--out", f->out, "Plateau-means file to write (CSV)")->required();
  add_segment_flags(cmd, f->seg);
  cmd->callback([f] {
    check_paths({f->log, f->seg.plan_path}, {f->out});
    const SegmentResult r = segment_log_file(f->log, f->seg);
    write_means(f->out, r.table,
                fmt::format("gyrocal segment: log {}, plateaus from {}, settle {:g} s", f->log, to_string(r.method),
                            f->seg.options.settle_s));
    fmt::print(summary(), "{}: {} plateaus from {}\n", f->out, r.table.rows.size(), to_string(r.method));
    if (r.changes_planned > 0)
      fmt::print(summary(),
                 "plan aligned: log time = {:.3f} s + {:.6f} x plan time; {} of {} planned rate changes matched, "
                 "RMS {:.3f} s\n",
                 r.offset_s, r.clock_scale, r.changes_matched, r.changes_planned, r.alignment_rms_s);
    for (int axis = 0; axis < 3; ++axis) {
      bool any = false;
      for (const Plateau& p : r.table.rows) any = any || p.axis == axis;
      if (!any) continue;
      fmt::print(summary(), "\nplateau means, {} axis (deg/s)\n{}", axis_letter(axis), means_table(r.table, axis));
    }
  });
}

}  // namespace gyrocal::cli
