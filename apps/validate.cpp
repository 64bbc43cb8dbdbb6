#include <cmath>
#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/thermal_check.hpp"
#include "gyrocal/evaluate/turns.hpp"
#include "gyrocal/report/tables.hpp"
#include "gyrocal/report/thermal_plot.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

// Each model file under the name of its stem; a repeated stem gets "#k", k its place in the list.
struct LoadedModels {
  std::vector<std::unique_ptr<Model>> owned;
  std::vector<NamedModel> named;
};

LoadedModels load_models(const std::vector<std::string>& paths) {
  LoadedModels models;
  for (const std::string& path : paths) {
    std::string name = std::filesystem::path(path).stem().string();
    for (const NamedModel& m : models.named)
      if (m.name == name) name += "#" + std::to_string(models.named.size() + 1);
    models.owned.push_back(load_model(path));
    models.named.push_back({name, models.owned.back().get()});
  }
  return models;
}

void validate_thermal(const std::string& model_path,
                      const std::string& log_path,
                      const LogReadOptions& read,
                      const std::string& json,
                      const std::string& plot) {
  check_paths({model_path, log_path}, {json, plot});
  const auto model = load_model(model_path);
  if (model->thermal_correction() == nullptr)
    throw_usage("validate --thermal: " + model_path + " has no thermal part (fit one with fit --thermal)");
  const ThermalSeries series = read_thermal_series(log_path, read);
  const ThermalCheck check = check_thermal(series, *model);
  print_warnings(check.warnings);
  if (!plot.empty()) {
    const std::string why = write_thermal_plot(series, dynamic_cast<const ThermalModel&>(*model), plot);
    if (!why.empty()) warn(why);
  }
  if (!json.empty()) write_json_file(json, thermal_check_to_json(check));
  fmt::print(summary(), "{}: thermal model {} on this session\n\n{}", log_path, model_path, thermal_check_table(check));
  if (!plot.empty()) fmt::print(summary(), "plot: {}\n", plot);
}

}  // namespace

void add_validate(CLI::App& app) {
  struct Flags {
    std::vector<std::string> models;
    std::string log, json;
    SegmentFlags seg;
    StaticFlags detect;
    double turn_deg = 0, min_turn_deg = 10;
    bool thermal = false;
    std::string plot;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "validate", "Compensate each plateau of a validation log with one or more models (the paper's Tables 2 to 4)");
  cmd->add_option("--model", f->models, "Model file (JSON); repeat for several")->required();
  cmd->add_option("--log", f->log, "Validation log (CSV, ULog, DataFlash or a ROS bag)")->required();
  cmd->add_option("--json", f->json,
                  "Write the results as JSON records: model, axis, rate_dps, raw_dps, compensated_dps, abs_error_dps "
                  "(with --turn-deg: the turns and rests, gyrocal.turns/1)");
  add_segment_flags(cmd, f->seg);
  auto* turn =
      cmd->add_option("--turn-deg", f->turn_deg,
                      "Turn test instead of plateaus: integrate every turn between two rests of a log without a "
                      "rate table, raw and compensated, against this angle, deg (0: report the angles only)")
          ->group("Turn test (no rate table)");
  cmd->add_option("--min-turn-deg", f->min_turn_deg, "Smaller motions between rests are not turns, deg")
      ->default_val(10.0)
      ->group("Turn test (no rate table)");
  add_static_flags(cmd, f->detect);
  const std::string thermal = "Temperature (--thermal)";
  cmd->add_flag("--thermal", f->thermal,
                "A thermal model on a static thermal session it was not fitted to: the bias drift per axis before and "
                "after (with --json: gyrocal.thermal-check/1)")
      ->group(thermal);
  cmd->add_option("--plot", f->plot,
                  "--thermal: the bias against temperature with the model's curve, heating and cooling apart (PNG)")
      ->group(thermal);
  cmd->callback([f, turn] {
    if (f->thermal) {
      if (turn->count() > 0) throw_usage("validate: --thermal and --turn-deg are two tests; give one");
      if (f->models.size() != 1) throw_usage("validate --thermal: give one --model");
      validate_thermal(f->models.front(), f->log, log_read_options(f->seg.source, f->seg.lsb_per_dps), f->json,
                       f->plot);
      return;
    }
    if (!f->plot.empty()) throw_usage("validate: --plot goes with --thermal");
    if (turn->count() > 0) {
      // Before anything is read: an angle no turn test means (nan, 1e308) is a usage error.
      if (!(f->turn_deg == 0 || (std::abs(f->turn_deg) >= 10 && std::abs(f->turn_deg) <= 3600)))
        throw_usage(fmt::format(
            "--turn-deg: expected 0 (the angles only) or a turn of 10 to 3600 deg either way, not {:g}", f->turn_deg));
      if (!(f->min_turn_deg > 0 && f->min_turn_deg <= 3600))
        throw_usage(
            fmt::format("--min-turn-deg: expected more than 0 and at most 3600 deg, not {:g}", f->min_turn_deg));
      check_paths({f->models.front(), f->log}, {f->json});
      if (f->models.size() != 1) throw_usage("validate --turn-deg: give one --model");
      const auto model = load_model(f->models.front());
      const LogReadOptions read = log_read_options(f->seg.source, f->seg.lsb_per_dps, f->detect.accel_lsb_per_g);
      const RateLog log = read_log(f->log, read);
      const TurnTest turns = check_turns(log, *model, f->detect.options, f->min_turn_deg);
      if (turns.turns.empty())
        throw_at(f->log, 0,
                 fmt::format("no turn of {:g} deg or more between two rests: a turn test needs a rest before and after "
                             "the turn",
                             f->min_turn_deg));
      if (!f->json.empty()) write_json_file(f->json, turns_to_json(turns, f->turn_deg));
      fmt::print(summary(), "{}: {} turn(s) between rests, model {}\n\n{}", f->log, turns.turns.size(),
                 f->models.front(), turns_table(turns, f->turn_deg));
      return;
    }
    std::vector<std::string> inputs = f->models;
    inputs.push_back(f->log);
    inputs.push_back(f->seg.plan_path);
    check_paths(inputs, {f->json});
    const LoadedModels loaded = load_models(f->models);
    const std::vector<NamedModel>& models = loaded.named;
    const SegmentResult seg = segment_log_file(f->log, f->seg);
    // A thermal model takes each plateau's temperature, from the log's temp column.
    std::vector<double> temps;
    bool thermal = false;
    for (const NamedModel& m : models) thermal |= m.model->thermal_correction() != nullptr;
    if (thermal)
      for (const PlateauTemperature& p :
           plateau_temperatures(f->log, log_read_options(f->seg.source, f->seg.lsb_per_dps), seg.table))
        temps.push_back(p.mean_c);
    const std::vector<ValidationRow> rows = validate(seg.table, models, thermal ? &temps : nullptr);
    if (!f->json.empty()) write_json_file(f->json, validation_to_json(rows));
    fmt::print(summary(), "{}: {} validation plateaus from {}\n\n{}\n{}", f->log, seg.table.rows.size(),
               to_string(seg.method), validation_tables(seg.table, models, rows), band_table(band_errors(rows)));
  });
}

}  // namespace gyrocal::cli
