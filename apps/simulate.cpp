#include <fmt/format.h>

#include "common.hpp"
#include "gyrocal/progress.hpp"
#include "gyrocal/sim.hpp"

namespace gyrocal::cli {

void add_simulate(CLI::App& app) {
  struct Flags {
    std::string plan, device = "paper", out;
    std::uint64_t seed = 1;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand("simulate", "Run a plan on the built-in rate table and MEMS gyro and write the log");
  cmd->add_option("--plan", f->plan, "Plan file (JSON) from gyrocal plan")->required();
  cmd->add_option("--device", f->device, "Device profile: paper, mpu6050 or a profile JSON file")->default_val("paper");
  cmd->add_option("--seed", f->seed, "Random seed; the same seed gives the same log, byte for byte")->default_val(1);
  cmd->add_option("--out", f->out, "Log file to write (CSV: t,gx,gy,gz,wx,wy,wz,temp; s, deg/s, deg C)")->required();
  cmd->callback([f] {
    const RatePlan plan = read_plan(f->plan);
    const DeviceProfile device = load_device(f->device);
    Progress progress("simulate");
    SimOptions options;
    options.seed = f->seed;
    options.progress = progress.callback();
    const RateLog log = simulate(plan, device, options);
    progress.finish();
    write_log(f->out, log,
              fmt::format("gyrocal simulate: plan {}, device {}, seed {}, {:g} Hz", f->plan, device.name, f->seed,
                          device.gyro.sample_rate_hz));
    fmt::print("{}: {} samples, {:.1f} s at {:g} Hz, device {}, seed {}\n", f->out, log.rows(),
               static_cast<double>(log.rows()) / device.gyro.sample_rate_hz, device.gyro.sample_rate_hz, device.name,
               f->seed);
  });
}

}  // namespace gyrocal::cli
