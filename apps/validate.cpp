#include <filesystem>
#include <fmt/format.h>

#include "gyrocal/core/json.hpp"
#include "gyrocal/report/tables.hpp"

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

}  // namespace

void add_validate(CLI::App& app) {
  struct Flags {
    std::vector<std::string> models;
    std::string log, json;
    SegmentFlags seg;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "validate", "Compensate each plateau of a validation log with one or more models (the paper's Tables 2 to 4)");
  cmd->add_option("--model", f->models, "Model file (JSON); repeat for several")->required();
  cmd->add_option("--log", f->log, "Validation log (CSV)")->required();
  cmd->add_option("--json", f->json,
                  "Write the results as JSON records: model, axis, rate_dps, raw_dps, compensated_dps, abs_error_dps");
  add_segment_flags(cmd, f->seg);
  cmd->callback([f] {
    std::vector<std::string> inputs = f->models;
    inputs.push_back(f->log);
    inputs.push_back(f->seg.plan_path);
    check_paths(inputs, {f->json});
    const LoadedModels loaded = load_models(f->models);
    const std::vector<NamedModel>& models = loaded.named;
    const SegmentResult seg = segment_log_file(f->log, f->seg);
    const std::vector<ValidationRow> rows = validate(seg.table, models);
    if (!f->json.empty()) write_json_file(f->json, validation_to_json(rows));
    fmt::print(summary(), "{}: {} validation plateaus from {}\n\n{}\n{}", f->log, seg.table.rows.size(),
               to_string(seg.method), validation_tables(seg.table, models, rows), band_table(band_errors(rows)));
  });
}

}  // namespace gyrocal::cli
