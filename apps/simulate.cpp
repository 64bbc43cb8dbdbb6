#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/sim/sim.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_simulate(CLI::App& app) {
  struct Flags {
    std::string plan, device = "paper", out;
    std::uint64_t seed = 1;
    bool is_static = false;
    double hours = 0, sample_rate_hz = 0;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd =
      app.add_subcommand("simulate", "Run a plan on the built-in rate table and MEMS gyro and write the log");
  auto* plan = cmd->add_option("--plan", f->plan, "Plan file (JSON) from gyrocal plan");
  auto* still =
      cmd->add_flag("--static", f->is_static, "No plan: the table at rest for --hours (a log for gyrocal allan)");
  plan->excludes(still);
  auto* hours = cmd->add_option("--hours", f->hours, "With --static: length of the log, h");
  cmd->add_option("--device", f->device, "Device profile: paper, mpu6050 or a profile JSON file")->default_val("paper");
  auto* rate = cmd->add_option(
      "--sample-rate-hz", f->sample_rate_hz,
      "Output rate, Hz, instead of the profile's (a whole fraction of its internal rate, 1000 Hz for the "
      "built-in profiles)");
  cmd->add_option("--seed", f->seed, "Random seed; the same seed gives the same log, byte for byte")
      ->default_val(1)
      ->check(whole_number());
  cmd->add_option("--out", f->out, "Log file to write (CSV: t,gx,gy,gz,wx,wy,wz,temp; s, deg/s, deg C)")->required();
  cmd->callback([f, hours, rate] {
    check_paths({f->plan, f->device}, {f->out});
    if (hours->count() > 0 && !(f->hours > 0 && f->hours * kSecondsPerHour <= kMaxPlanSeconds))
      throw_usage(fmt::format("--hours: the length of the log must be > 0 h and at most {:g} h",
                              kMaxPlanSeconds / kSecondsPerHour));
    if (rate->count() > 0 && !(f->sample_rate_hz > 0)) throw_usage("--sample-rate-hz: the output rate must be > 0 Hz");
    RatePlan plan;
    if (f->is_static) {
      if (!(f->hours > 0)) throw_usage("simulate --static: give --hours, the length of the log in h");
      plan = make_static_plan(f->hours * kSecondsPerHour);
    } else if (!f->plan.empty()) {
      if (f->hours > 0) throw_usage("simulate: --hours goes with --static; a plan has its own length");
      plan = read_plan(f->plan);
    } else {
      throw_usage("simulate: give --plan plan.json, or --static --hours H");
    }
    DeviceProfile device = load_device(f->device);
    if (f->sample_rate_hz > 0) device = with_sample_rate(device, f->sample_rate_hz);
    const double fs = device.gyro.sample_rate_hz;
    Progress progress("simulate");
    SimOptions options;
    options.seed = f->seed;
    options.progress = progress.callback();
    const std::string source = f->is_static ? fmt::format("static, {:g} h", f->hours) : "plan " + f->plan;
    LogWriter writer(
        f->out, {"t", "gx", "gy", "gz", "wx", "wy", "wz", "temp"},
        fmt::format("gyrocal simulate: {}, device {}, seed {}, {:g} Hz", source, device.name, f->seed, fs));
    options.sink = [&](const RateLog& block) { writer.write(block); };
    simulate(plan, device, options);
    writer.commit();
    progress.finish();
    fmt::print(summary(), "{}: {} samples, {:.1f} s at {:g} Hz, device {}, seed {}\n", f->out, writer.rows(),
               static_cast<double>(writer.rows()) / fs, fs, device.name, f->seed);
  });
}

}  // namespace gyrocal::cli
