#include <fmt/format.h>

#include "common.hpp"
#include "gyrocal/error.hpp"
#include "gyrocal/model.hpp"

namespace gyrocal::cli {

void add_fit(CLI::App& app) {
  struct Flags {
    std::string means, log, model = "linear", out;
    SegmentFlags seg;
  };
  auto f = std::make_shared<Flags>();
  std::string models;
  for (const ModelType& t : model_types()) models += "\n  " + t.name + ": " + t.description;
  CLI::App* cmd = app.add_subcommand("fit", "Fit a compensation model to plateau means");
  auto* means = cmd->add_option("--means", f->means, "Plateau-means file (CSV) from gyrocal segment");
  auto* log = cmd->add_option("--log", f->log, "Or a calibration log, segmented first (see gyrocal segment)");
  means->excludes(log);
  cmd->add_option("--model", f->model, "Model to fit:" + models)->default_val("linear");
  cmd->add_option("--out", f->out, "Model file to write (JSON)")->required();
  add_segment_flags(cmd, f->seg);
  cmd->callback([f] {
    const ModelType& type = find_model_type(f->model);
    PlateauTable table;
    if (!f->means.empty()) table = read_means(f->means);
    else if (!f->log.empty()) table = segment_log_file(f->log, f->seg).table;
    else throw_usage("fit: give --means (plateau means) or --log");
    const auto model = type.fit(table, Json::object());
    save_model(f->out, *model);
    fmt::print("{}: {} model from {} plateaus, {} parameters\n{}", f->out, model->type(), table.rows.size(),
               model->parameter_count(), model->summary());
  });
}

}  // namespace gyrocal::cli
