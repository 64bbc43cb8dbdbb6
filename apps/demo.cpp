#include <chrono>
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/compare.hpp"
#include "gyrocal/evaluate/metrics.hpp"
#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/paper/reproduce.hpp"
#include "gyrocal/report/nn_plots.hpp"
#include "gyrocal/report/tables.hpp"
#include "gyrocal/sim/sim.hpp"

#include "common.hpp"
#include "progress.hpp"

namespace gyrocal::cli {

void add_demo(CLI::App& app) {
  struct Flags {
    std::string out = "demo-out", device = "paper";
    std::uint64_t seed = 1;
  };
  auto f = std::make_shared<Flags>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "The source paper's experiment end to end on the simulator: R5 plan to 75 deg/s on three frames, "
      "plateau means, least-squares b and K, six validation runs (Tables 1 to 4)");
  cmd->add_option("--out", f->out, "Folder for every file the run makes (plan, logs, means, model, results)")
      ->default_val("demo-out");
  cmd->add_option("--seed", f->seed, "Random seed (the validation runs use seed + 1)")
      ->default_val(1)
      ->check(whole_number());
  cmd->add_option("--device", f->device, "Device profile: " + device_choices() + ", or a profile JSON file")
      ->default_val("paper");
  cmd->callback([f] {
    namespace fs = std::filesystem;
    const auto start = std::chrono::steady_clock::now();
    const DeviceProfile device = load_device(f->device);  // a bad --device creates nothing
    make_output_folder(f->out);
    auto path = [&](const std::string& name) { return (fs::path(f->out) / name).string(); };

    // 1. Plan: the paper's 23 rate points per frame, 2 min each, forward then reverse.
    SeriesPlanOptions po;  // R5, 1 to 75 deg/s, 120 s holds, outer/middle/inner
    const RatePlan plan = make_series_plan(po);
    write_plan(path("plan.json"), plan);
    RateListPlanOptions vo;
    vo.rates_dps = paper_validation_rates_dps();
    vo.timing.hold_s = 30;
    const RatePlan vplan = make_rate_list_plan(vo);
    write_plan(path("validation-plan.json"), vplan);

    // 2. Simulate both runs.
    SimOptions so;
    so.seed = f->seed;
    Progress progress("simulate");
    so.progress = progress.callback();
    const RateLog cal = simulate(plan, device, so);
    progress.finish();
    so.seed = f->seed + 1;
    so.progress = nullptr;
    const RateLog val = simulate(vplan, device, so);
    write_log(path("calibration.csv"), cal,
              fmt::format("gyrocal demo: calibration run, device {}, seed {}", device.name, f->seed));
    write_log(path("validation.csv"), val,
              fmt::format("gyrocal demo: validation run, device {}, seed {}", device.name, f->seed + 1));

    // 3. Plateau means (Table 1 for each frame), 4. least-squares b and K.
    SegmentOptions seg;
    SegmentResult cal_seg = segment(cal, &plan, seg);
    print_warnings(cal_seg.warnings);
    write_means(path("means.csv"), cal_seg.table, "gyrocal demo: calibration plateau means");
    const LinearModel linear = fit_linear(cal_seg.table);
    save_model(path("linear.json"), linear);
    // The paper's network on the same plateau means, with the paper tool's defaults.
    NnSettings nn_settings;
    nn_settings.seed = f->seed;
    NnFit nn = fit_nn(FitData{cal_seg.table, nullptr, {}}, nn_settings);
    save_model(path("nn.json"), *nn.model);
    const PlotResult plots = write_nn_plots(nn, path("nn"));
    if (!plots.note.empty()) warn(plots.note);

    // 5. Validation (Tables 2 to 4).
    SegmentResult val_seg = segment(val, &vplan, seg);
    print_warnings(val_seg.warnings);
    write_means(path("validation-means.csv"), val_seg.table, "gyrocal demo: validation plateau means");
    const std::vector<NamedModel> models = {{"linear", &linear}, {"nn", nn.model.get()}};
    const std::vector<ValidationRow> rows = validate(val_seg.table, models);
    write_json_file(path("results.json"), validation_to_json(rows));
    // 6. Every model, cross-validated leave-one-rate-out, and scored on the validation runs.
    CompareOptions co;
    co.models = comparison_models({}, kComparePolyDegree, kCompareNnRestarts, f->seed);  // as gyrocal compare does
    co.validation = &val_seg.table;
    co.seed = f->seed;
    Progress compare_progress("compare");
    co.progress = compare_progress.callback();
    const Comparison comparison = compare_models(cal_seg.table, co);
    compare_progress.finish();
    // The same folds scored on the rates the gyro senses (compare --sensed-only).
    co.sensed_from_dps = sensed_from_metrics(cal_seg.table);
    const Comparison sensed = rescore(comparison, co);
    const Json compare_json = comparison_to_json(comparison);
    write_json_file(path("compare.json"), compare_json);
    // 7. One page of it all.
    const Json validation_json = validation_to_json(rows);
    ReportInput report;
    report.title =
        fmt::format("gyrocal demo: the rate-table experiment on the '{}' device, seed {}", device.name, f->seed);
    report.models = {{"linear.json", linear.to_json()}, {"nn.json", nn.model->to_json()}};
    report.means = &cal_seg.table;
    report.log = &cal;
    report.log_name = "calibration.csv";
    report.validation = &validation_json;
    report.compare = &compare_json;
    const Json metrics_json = metrics_to_json(compute_metrics(cal_seg.table));
    report.metrics = &metrics_json;
    write_report(path("report.html"), report, {});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    fmt::print("gyrocal demo: the source paper's rate-table experiment on the '{}' device, seed {}\n", device.name,
               f->seed);
    fmt::print("calibration: {} steps, {} samples at {:g} Hz; validation: {} runs, {} samples\n\n", plan.steps.size(),
               cal.rows(), device.gyro.sample_rate_hz, vplan.steps.size(), val.rows());
    const char* frames[] = {"outer frame (x)", "middle frame (y)", "inner frame (z)"};
    for (int axis = 0; axis < 3; ++axis)
      fmt::print("Table 1, {}: plateau means (deg/s)\n{}\n", frames[axis], means_table(cal_seg.table, axis));
    fmt::print("Least-squares model over all three frames\n{}\n", linear.summary());
    fmt::print("Neural network on the same plateau means\n{}\n", models[1].model->summary());
    fmt::print("{}\n{}\n", validation_tables(val_seg.table, models, rows), band_table(band_errors(rows)));
    fmt::print("Files in {}/ (each step can be rerun by hand):\n", f->out);
    const std::string d = f->out;
    fmt::print(
        "  gyrocal plan --series R5 --max-dps 75 --out {0}/plan.json\n"
        "  gyrocal simulate --plan {0}/plan.json --device {1} --seed {2} --out {0}/calibration.csv\n"
        "  gyrocal segment --log {0}/calibration.csv --plan {0}/plan.json --out {0}/means.csv\n"
        "  gyrocal fit --means {0}/means.csv --model linear --out {0}/linear.json\n"
        "  gyrocal fit --means {0}/means.csv --model nn --seed {2} --out {0}/nn.json\n"
        "  gyrocal plan --rates {4} --hold-s 30 --frames outer --out {0}/validation-plan.json\n"
        "  gyrocal simulate --plan {0}/validation-plan.json --device {1} --seed {3} --out {0}/validation.csv\n"
        "  gyrocal validate --model {0}/linear.json --model {0}/nn.json --log {0}/validation.csv --json "
        "{0}/results.json\n"
        "  gyrocal compare --means {0}/means.csv --validation-log {0}/validation.csv --plan {0}/validation-plan.json "
        "--seed {2} --json {0}/compare.json\n\n",
        d, f->device, f->seed, f->seed + 1, fmt::format("{:g}", fmt::join(vo.rates_dps, ",")));
    fmt::print(
        "Which model to use: every model type, fitted again without each rate (poly of degree 3, the network\n"
        "with 5 restarts inside each fold)\n{}\n",
        comparison_table(comparison));
    fmt::print("The same, on the rates the gyro senses (gyrocal compare --sensed-only)\n{}",
               comparison_table(sensed, false));
    info(fmt::format("demo: {:.2f} s", seconds));
  });
}

}  // namespace gyrocal::cli
