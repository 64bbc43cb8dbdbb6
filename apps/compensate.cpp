#include "gyrocal/deploy/compensate.hpp"

#include <fmt/format.h>

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_compensate(CLI::App& app) {
  struct Flags {
    std::string model, in, out;
    double lsb_per_dps = 0, accel_lsb_per_g = 0;
    LogSourceFlags source;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "compensate",
      "Stream a log through a model: same columns, gx,gy,gz replaced by compensated rates (deg/s), and ax,ay,az by "
      "the specific force (m/s^2) when the model has an accelerometer part");
  cmd->add_option("--model", f->model, "Model file (JSON)")->required();
  cmd->add_option("--in", f->in, "Log to compensate (CSV, ULog, DataFlash or a ROS bag)")->required();
  cmd->add_option("--out", f->out, "Compensated log to write (CSV)")->required();
  cmd->add_option("--lsb-per-dps", f->lsb_per_dps, "Read gx,gy,gz as raw counts with this sensitivity, LSB/(deg/s)")
      ->check(positive_finite());
  cmd->add_option("--accel-lsb-per-g", f->accel_lsb_per_g, "Read ax,ay,az as raw counts with this sensitivity, LSB/g")
      ->check(positive_finite());
  add_log_source_flags(cmd, f->source);
  cmd->callback([f] {
    check_paths({f->model, f->in}, {f->out});
    const auto model = load_model(f->model);
    Progress progress("compensate");
    CompensateOptions options;
    options.read = log_read_options(f->source, f->lsb_per_dps, f->accel_lsb_per_g);
    options.progress = progress.callback();
    const CompensateSummary s = compensate_file(*model, f->in, f->out, options);
    progress.finish();
    print_warnings(s.warnings);
    fmt::print(summary(), "{}: {} rows compensated with the {} model {}\n", f->out, s.rows, model->type(), f->model);
  });
}

}  // namespace gyrocal::cli
