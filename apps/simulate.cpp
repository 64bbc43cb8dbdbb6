#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/sim/handheld.hpp"
#include "gyrocal/sim/sim.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_simulate(CLI::App& app) {
  struct Flags {
    std::string plan, device = "paper", out;
    std::uint64_t seed = 1;
    bool is_static = false;
    double hours = 0, sample_rate_hz = 0, dlpf_hz = 0, g_sensitivity_dps_per_g = 0;
    int dlpf_mode = 0;
    HandheldOptions hand;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd =
      app.add_subcommand("simulate", "Run a plan on the built-in rate table and MEMS gyro and write the log");
  auto* plan =
      cmd->add_option("--plan", f->plan,
                      "Plan file (JSON) from gyrocal plan: a rate plan, or a hand-held procedure (plan --procedure)");
  auto* still =
      cmd->add_flag("--static", f->is_static, "No plan: the table at rest for --hours (a log for gyrocal allan)");
  plan->excludes(still);
  auto* hours = cmd->add_option("--hours", f->hours, "With --static: length of the log, h");
  cmd->add_option("--device", f->device, "Device profile: " + device_choices() + ", or a profile JSON file")
      ->default_val("paper");
  auto* rate = cmd->add_option(
      "--sample-rate-hz", f->sample_rate_hz,
      "Output rate, Hz, instead of the profile's (a whole fraction of its internal rate, 1000 Hz for the "
      "built-in profiles)");
  auto* dlpf_mode =
      cmd->add_option("--dlpf-mode", f->dlpf_mode,
                      "The chip's low-pass setting from the profile's list (MPU-6050 DLPF_CFG 0 to 6; 0 is "
                      "256 Hz at 8 kHz)");
  auto* dlpf_hz = cmd->add_option("--dlpf-hz", f->dlpf_hz,
                                  "Or the low-pass bandwidth, Hz, at the profile's internal rate (0: none)");
  dlpf_mode->excludes(dlpf_hz);
  const std::string hand = "Hand-held procedures";
  cmd->add_option("--pose-error-deg", f->hand.pose_error_deg, "Each pose's tilt off the planned one, deg (1 sigma)")
      ->default_val(f->hand.pose_error_deg)
      ->group(hand);
  cmd->add_option("--wobble-deg", f->hand.wobble_deg, "The hand's wobble during motions, deg")
      ->default_val(f->hand.wobble_deg)
      ->group(hand);
  cmd->add_option("--rate-variation", f->hand.rate_variation, "Warp of each motion's rate profile, fraction")
      ->default_val(f->hand.rate_variation)
      ->group(hand);
  cmd->add_option("--g-sensitivity-dps-per-g", f->g_sensitivity_dps_per_g,
                  "Add the gyro's g-sensitivity, deg/s per g on each axis (0.1 in the MPU-6050 datasheet)")
      ->group(hand);
  cmd->add_option("--seed", f->seed, "Random seed; the same seed gives the same log, byte for byte")
      ->default_val(1)
      ->check(whole_number());
  cmd->add_option("--out", f->out, "Log file to write (CSV: t,gx,gy,gz,wx,wy,wz,temp; s, deg/s, deg C)")->required();
  cmd->callback([f, hours, rate, dlpf_mode, dlpf_hz] {
    check_paths({f->plan, f->device}, {f->out});
    if (hours->count() > 0 && !(f->hours > 0 && f->hours * kSecondsPerHour <= kMaxPlanSeconds))
      throw_usage(fmt::format("--hours: the length of the log must be > 0 h and at most {:g} h",
                              kMaxPlanSeconds / kSecondsPerHour));
    if (rate->count() > 0 && !(f->sample_rate_hz > 0)) throw_usage("--sample-rate-hz: the output rate must be > 0 Hz");
    DeviceProfile device = load_device(f->device);
    if (dlpf_mode->count() > 0) device = with_dlpf_mode(device, f->dlpf_mode);
    if (dlpf_hz->count() > 0) device = with_lowpass(device, f->dlpf_hz);
    if (f->sample_rate_hz > 0) device = with_sample_rate(device, f->sample_rate_hz);
    if (f->g_sensitivity_dps_per_g != 0) {
      if (!std::isfinite(f->g_sensitivity_dps_per_g) || std::abs(f->g_sensitivity_dps_per_g) > 10)
        throw_usage("--g-sensitivity-dps-per-g: expected -10 to 10 deg/s per g");
      device.gyro.g_sensitivity_dps_per_mps2 =
          Eigen::Matrix3d::Identity() * (f->g_sensitivity_dps_per_g / kStandardGravity);
    }
    if (!f->plan.empty() && !f->is_static) {
      const Json doc = read_json_file(f->plan);
      if (is_procedure(doc)) {
        const Procedure proc = with_json_errors(f->plan, [&] { return procedure_from_json(doc, f->plan); });
        HandheldOptions o = f->hand;
        o.seed = f->seed;
        const RateLog log = simulate_handheld(proc, device, o);
        write_log(f->out, log,
                  fmt::format("gyrocal simulate: {} procedure {}, device {}, seed {}, {:g} Hz", to_string(proc.kind),
                              f->plan, device.name, f->seed, device.gyro.sample_rate_hz));
        fmt::print(summary(),
                   "{}: {} samples, {:.1f} s at {:g} Hz, hand-held {} session of {} rests, device {}, seed {}\n",
                   f->out, log.rows(), static_cast<double>(log.rows()) / device.gyro.sample_rate_hz,
                   device.gyro.sample_rate_hz, to_string(proc.kind), proc.poses(), device.name, f->seed);
        return;
      }
    }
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
