#include <filesystem>
#include <fmt/format.h>

#include "common.hpp"
#include "gyrocal/validate.hpp"

namespace gyrocal::cli {

std::vector<NamedModel> load_models(const std::vector<std::string>& paths) {
  std::vector<NamedModel> models;
  for (const std::string& path : paths) {
    std::string name = std::filesystem::path(path).stem().string();
    for (const NamedModel& m : models)
      if (m.name == name) name += "#" + std::to_string(models.size() + 1);
    models.push_back({name, load_model(path)});
  }
  return models;
}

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
    const std::vector<NamedModel> models = load_models(f->models);
    const SegmentResult seg = segment_log_file(f->log, f->seg);
    const std::vector<ValidationRow> rows = validate(seg.table, models);
    if (!f->json.empty()) write_json_file(f->json, validation_to_json(rows));
    fmt::print("{}: {} validation plateaus from {}\n\n{}\n{}", f->log, seg.table.rows.size(), seg.method,
               validation_tables(seg.table, models, rows), band_table(band_errors(rows)));
  });
}

}  // namespace gyrocal::cli
