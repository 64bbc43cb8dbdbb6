// gyrocal compare-procedures: one simulated device calibrated by rate table, Ferraris and
// multi-position over many seeds, and which recovers which parameter.
#include <fmt/format.h>

#include "gyrocal/evaluate/procedures.hpp"
#include "gyrocal/sim/sim.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_compare_procedures(CLI::App& app) {
  struct Flags {
    std::string device = "mpu6050";
    ProcedureComparisonOptions options;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "compare-procedures",
      "Calibrate one simulated device by rate table, Ferraris and multi-position over many seeds: which recovers "
      "which parameter");
  cmd->add_option("--device", f->device, "Device profile with an accelerometer: mpu6050 or a profile JSON file")
      ->capture_default_str();
  cmd->add_option("--seeds", f->options.seeds, "Seeds (sessions of each kind)")
      ->capture_default_str()
      ->check(whole_number());
  cmd->add_option("--pose-error-deg", f->options.pose_error_deg, "Hand-held poses' tilt off the planned ones, deg")
      ->capture_default_str();
  cmd->add_option("--hold-s", f->options.hold_s, "The rate table's hold at each rate, s")->capture_default_str();
  cmd->callback([f] {
    check_paths({f->device}, {});
    const DeviceProfile device = load_device(f->device);
    Progress progress("compare-procedures");
    f->options.progress = progress.callback();
    const ProcedureComparison c = compare_procedures(device, f->options);
    progress.finish();
    fmt::print(summary(), "{}", procedure_comparison_table(c));
  });
}

}  // namespace gyrocal::cli
