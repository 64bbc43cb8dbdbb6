#include "gyrocal/evaluate/compare.hpp"

#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/models/model.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_compare(CLI::App& app) {
  struct Flags {
    std::string means, models, json, validation_log, validation_means;
    SegmentFlags seg;
    CompareOptions options;
    int degree = kComparePolyDegree, restarts = kCompareNnRestarts;
    bool sensed_only = false;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "compare", "Rank models by leave-one-rate-out cross-validation on plateau means, low and high band");
  cmd->add_option("--means", f->means, "Plateau-means file (CSV) from gyrocal segment")->required();
  cmd->add_option("--models", f->models,
                  "Models to compare, comma-separated (default: all of linear,linear-asym,poly,table,nn)");
  cmd->add_option(
      "--json", f->json,
      "Write JSON records: model, axis, rate_dps, abs_error_dps per held-out plateau; one summary per model");
  auto* vlog = cmd->add_option("--validation-log", f->validation_log,
                               "Also score the models fitted on all means on this validation log's plateaus");
  auto* vmeans =
      cmd->add_option("--validation-means", f->validation_means, "Or on these validation plateau means (CSV)");
  vlog->excludes(vmeans);
  cmd->add_option("--low-band-dps", f->options.low_band_dps, "Upper limit of the low band, deg/s")
      ->default_val(f->options.low_band_dps)
      ->check(positive_finite());
  cmd->add_option("--bootstrap", f->options.bootstrap_resamples, "Bootstrap resamples for the intervals")
      ->default_val(f->options.bootstrap_resamples)
      ->check(whole_number());
  cmd->add_option("--confidence", f->options.confidence, "Confidence of the intervals")
      ->default_val(f->options.confidence)
      ->check(CLI::Range(0.5, 0.999));
  cmd->add_option("--seed", f->options.seed, "Seed of the bootstrap and of the network's first restart")
      ->default_val(f->options.seed)
      ->check(whole_number());
  cmd->add_option("--degree", f->degree, "Odd degree of the poly model")->default_val(f->degree);
  cmd->add_option("--restarts", f->restarts, "Network restarts inside each fold (the lowest validation error wins)")
      ->default_val(f->restarts)
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--sensed-only", f->sensed_only,
                "Score only the rates the gyro senses: leave out the plateaus below the threshold that gyrocal metrics "
                "finds on these means, per axis");
  add_segment_flags(cmd, f->seg);
  cmd->callback([f] {
    check_paths({f->means, f->validation_log, f->validation_means, f->seg.plan_path}, {f->json});
    std::vector<std::string> names = split_list(f->models);
    for (const std::string& name : names)
      if (name.empty()) throw_usage("--models: empty entry in '" + f->models + "'");
    CompareOptions options = f->options;
    options.models = comparison_models(names, f->degree, f->restarts, f->options.seed);
    options.validate();  // before any file is read
    const PlateauTable means = read_means(f->means);
    PlateauTable validation;
    if (!f->validation_log.empty())
      validation = segment_log_file(f->validation_log, f->seg).table;
    else if (!f->validation_means.empty())
      validation = read_means(f->validation_means);
    if (!validation.rows.empty()) options.validation = &validation;
    if (f->sensed_only) options.sensed_from_dps = sensed_from_metrics(means);
    Progress progress("compare");
    options.progress = progress.callback();
    const Comparison c = compare_models(means, options);
    progress.finish();
    if (!f->json.empty()) write_json_file(f->json, comparison_to_json(c));
    fmt::print(summary(), "{}: {} plateaus; poly of degree {}, the network with {} restarts inside each fold\n\n{}",
               f->means, means.rows.size(), f->degree, f->restarts, comparison_table(c));
  });
}

}  // namespace gyrocal::cli
