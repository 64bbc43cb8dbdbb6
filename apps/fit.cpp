#include <charconv>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <optional>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/files.hpp"
#include "gyrocal/core/input_file.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/models/thermal_fit.hpp"
#include "gyrocal/report/nn_plots.hpp"
#include "gyrocal/report/tables.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

// fit --report: the page of the model just written, with what it was fitted on.
void fit_report(const std::string& report,
                const std::string& out,
                const Model& model,
                const PlateauTable* means,
                const RateLog* log,
                const std::string& input,
                const std::vector<std::string>& warnings,
                const std::string& text = "",
                const ThermalSeries* thermal = nullptr) {
  if (report.empty()) return;
  ReportInput in;
  in.thermal = thermal;
  if (!text.empty()) in.texts.emplace_back("What gyrocal fit printed:", text);
  in.models.emplace_back(out, model.to_json());
  in.means = means;
  in.log = log;
  in.log_name = input;
  in.warnings = warnings;
  write_report(report, in, {input});
}

// The network's flags, one for each setting of nn_setting_specs(), passed on only when given.
struct NnFlags {
  std::vector<std::string> values;  // in the order of nn_setting_specs()
  std::vector<CLI::Option*> options;
  bool no_plots = false;
};

void add_nn_flags(CLI::App* cmd, NnFlags& f) {
  const std::string group = "Network (--model nn)";
  const std::vector<NnSettingSpec>& specs = nn_setting_specs();
  f.values.resize(specs.size());
  f.options.assign(specs.size(), nullptr);
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (!specs[i].on_command_line) continue;
    f.options[i] = cmd->add_option(specs[i].flag(), f.values[i],
                                   fmt::format("{} (default {})", specs[i].help, specs[i].default_text()))
                       ->group(group);
    static const char* const type_names[] = {"FLOAT", "INT", "NAME", "SIZES"};
    f.options[i]->type_name(type_names[static_cast<int>(specs[i].kind)]);
  }
  cmd->add_flag("--no-plots", f.no_plots, "Do not write the regression and performance plots")->group(group);
}

// The given flags as network settings (JSON), each value read as its setting's kind.
Json nn_settings(const NnFlags& f) {
  Json s = Json::object();
  const std::vector<NnSettingSpec>& specs = nn_setting_specs();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (!f.options[i] || f.options[i]->count() == 0) continue;
    const NnSettingSpec& p = specs[i];
    const std::string& text = f.values[i];
    switch (p.kind) {
      case NnSettingSpec::Kind::sizes: {
        Json sizes = Json::array();
        for (double v : parse_number_list(text, p.flag())) {
          if (v != std::floor(v)) throw_usage(p.flag() + ": expected whole numbers of units, such as 5 or 8,4");
          sizes.push_back(static_cast<long long>(v));
        }
        s[p.key] = sizes;
        break;
      }
      case NnSettingSpec::Kind::text:
        s[p.key] = text;
        break;
      case NnSettingSpec::Kind::integer: {
        long long v = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
        if (ec != std::errc() || end != text.data() + text.size())
          throw_usage(p.flag() + ": expected a whole number, not '" + text + "'");
        s[p.key] = v;
        break;
      }
      case NnSettingSpec::Kind::real: {
        const std::vector<double> v = parse_number_list(text, p.flag());
        if (v.size() != 1) throw_usage(p.flag() + ": expected one number, not '" + text + "'");
        s[p.key] = v[0];
        break;
      }
    }
  }
  return s;
}

// fit --procedure: a hand-held session.
struct HandheldFlags {
  std::string procedure, parts, intervals;
  HandheldFitOptions options;  // --turn-deg, --gravity-mps2 and --g-sensitivity, with its defaults
  StaticFlags detect;
};

void add_handheld_flags(CLI::App* cmd, HandheldFlags& f) {
  const std::string group = "Without a rate table (--procedure)";
  cmd->add_option("--procedure", f.procedure,
                  "Calibrate from a hand-held session instead of plateaus: ferraris (six poses and three turns) or "
                  "multi-position; the log needs ax,ay,az")
      ->group(group);
  cmd->add_option("--turn-deg", f.options.turn_deg,
                  "ferraris: each turn's angle, deg (+ counter-clockwise seen from above; the direction is read from "
                  "the data)")
      ->capture_default_str()
      ->group(group);
  cmd->add_option(
         "--parts", f.parts,
         "Hand annotation instead of the detector: JSON {\"x_p\": [first_row, last_row], ..., \"x_rot\": [...]}, "
         "data rows from 0")
      ->group(group);
  cmd->add_flag("--g-sensitivity", f.options.g_sensitivity, "Also fit the gyro's g-sensitivity G, deg/s per m/s^2")
      ->group(group);
  cmd->add_option("--gravity-mps2", f.options.gravity_mps2, "Local gravity, m/s^2")
      ->capture_default_str()
      ->group(group);
  cmd->add_option("--intervals", f.intervals, "Write the static intervals found (CSV, for a plot)")->group(group);
  add_static_flags(cmd, f.detect);
}

void fit_handheld_verb(const HandheldFlags& h,
                       const std::string& log_path,
                       const LogSourceFlags& source,
                       double lsb_per_dps,
                       double full_scale_dps,
                       const std::string& out,
                       const std::string& report) {
  HandheldFitOptions o = h.options;
  o.procedure = parse_procedure(h.procedure);
  o.full_scale_dps = full_scale_dps;
  o.detect = h.detect.options;
  o.validate();
  if (!h.parts.empty()) o.parts = read_parts(h.parts, o.procedure);
  const LogReadOptions read = log_read_options(source, lsb_per_dps, h.detect.accel_lsb_per_g);
  const RateLog log = read_log(log_path, read);
  const StaticDetection detection = detect_static(log, o.detect);
  HandheldFit fit;
  try {
    fit = fit_handheld(log, o, &detection);
  } catch (const Error& e) {
    if (h.intervals.empty()) throw;
    // The intervals are what tells why a fit was refused: written although nothing else is.
    AtomicFile file(h.intervals);
    file.write(static_intervals_csv(detection));
    file.commit_alone();
    throw Error(
        fmt::format("{}\n(the {} static intervals found are in {})", e.what(), detection.intervals.size(), h.intervals),
        e.kind());
  }
  if (!h.intervals.empty()) {
    AtomicFile file(h.intervals);
    file.write(static_intervals_csv(fit.detection));
    file.commit();
  }
  save_model(out, fit.model);
  print_warnings(fit.warnings);
  fit_report(report, out, fit.model, nullptr, &log, log_path, fit.warnings, handheld_report(fit));
  const StaticDetection& d = fit.detection;
  fmt::print(summary(),
             "{}: {} static intervals found (reference noise SD gyro {:.4f} {:.4f} {:.4f} deg/s, accel {:.4f} {:.4f} "
             "{:.4f} m/s^2){}\n\n{}\n",
             log_path, d.intervals.size(), std::sqrt(d.gyro_noise_var_dps2[0]), std::sqrt(d.gyro_noise_var_dps2[1]),
             std::sqrt(d.gyro_noise_var_dps2[2]), std::sqrt(d.accel_noise_var_mps4[0]),
             std::sqrt(d.accel_noise_var_mps4[1]), std::sqrt(d.accel_noise_var_mps4[2]),
             o.parts.empty() ? "" : "; the poses and turns are the --parts annotation", handheld_report(fit));
  fmt::print(summary(), "{}: {} model from a {} session, {} parameters\n{}", out, fit.model.type(), h.procedure,
             fit.model.parameter_count(), fit.model.summary());
  if (o.procedure == ProcedureKind::multi_position)
    fmt::print(summary(), "  gravity direction carried between poses: RMS error {:.3f} deg over {} motions\n",
               fit.gyro_direction_rms_deg, fit.motions_used);
}

// fit --thermal: the bias against temperature from a static session.
struct ThermalFlags {
  bool thermal = false;
  bool soaks = false;
  std::string base;
  ThermalFitOptions options;  // --bin-c, --min-span-c with their defaults
  std::string hysteresis = "auto";
  std::string weights = "temperature";
};

void add_thermal_flags(CLI::App* cmd, ThermalFlags& f) {
  const std::string group = "Temperature (--thermal)";
  cmd->add_flag("--thermal", f.thermal,
                "Fit the bias against the log's temp column from a static thermal session (plan --thermal); "
                "--degree 0-6 or auto (default 3)")
      ->group(group);
  cmd->add_flag("--soaks", f.soaks,
                "--thermal from rate-table runs at several soak temperatures (plan --temperatures): a linear model "
                "at each soak, then its bias and K as polynomials of the temperature (--degree; default auto)")
      ->group(group);
  cmd->add_option("--base", f.base,
                  "A model (JSON) to put the thermal part in front of: its bias, taken at one temperature, is "
                  "replaced by the thermal curve")
      ->group(group);
  cmd->add_option("--bin-c", f.options.bin_c, "Width of the temperature bins, each counted once, deg C")
      ->capture_default_str()
      ->group(group);
  cmd->add_option("--min-span-c", f.options.min_span_c, "Least span of temperatures accepted, deg C")
      ->capture_default_str()
      ->group(group);
  cmd->add_option("--hysteresis", f.hysteresis,
                  "The temperature's lag behind the sensor: auto (kept when it lowers the held-out error by 10 %), "
                  "lag (always), off")
      ->capture_default_str()
      ->group(group);
  cmd->add_option("--weights", f.weights,
                  "temperature: each temperature bin counts once (default); time: every second counts once, as a "
                  "fit to all the samples does (for comparison)")
      ->capture_default_str()
      ->group(group);
}

void fit_thermal_verb(const ThermalFlags& t,
                      const std::string& degree,
                      const std::string& log_path,
                      const SegmentFlags& seg,
                      const std::string& out,
                      const std::string& report) {
  const LogSourceFlags& source = seg.source;
  const double lsb_per_dps = seg.lsb_per_dps;
  ThermalFitOptions o = t.options;
  o.hysteresis = parse_hysteresis(t.hysteresis);
  if (t.weights != "temperature" && t.weights != "time")
    throw_usage("fit --thermal: --weights takes temperature or time, not '" + t.weights + "'");
  o.equal_temperature_weights = t.weights == "temperature";
  if (degree == "auto") {
    o.degree = -1;
  } else if (!degree.empty()) {
    const std::vector<double> d = parse_number_list(degree, "--degree");
    if (d.size() != 1 || d[0] != std::floor(d[0])) throw_usage("fit --thermal: --degree takes 0 to 6 or auto");
    o.degree = static_cast<int>(d[0]);
  }
  if (t.soaks) {
    if (degree.empty()) o.degree = -1;
    o.validate();
    if (!t.base.empty()) throw_usage("fit --thermal --soaks: the soaks' fit is a model of its own; leave out --base");
    const PlateauTable means = segment_log_file(log_path, seg).table;
    const auto temps = plateau_temperatures(log_path, log_read_options(source, lsb_per_dps), means);
    ThermalFit fit = fit_thermal_soaks(means, temps, o);
    save_model(out, *fit.model);
    print_warnings(fit.report.warnings);
    fit_report(report, out, *fit.model, &means, nullptr, log_path, fit.report.warnings);
    fmt::print(summary(), "{}: {}\n{}: thermal model with a scale part, {} parameters\n{}", log_path, fit.report.text(),
               out, fit.model->parameter_count(), fit.model->summary());
    return;
  }
  o.validate();
  std::unique_ptr<Model> base = t.base.empty() ? nullptr : load_model(t.base);
  if (base && base->thermal_correction())
    throw_usage("fit --thermal: the --base model has a thermal part already; give the model without it");
  const ThermalSeries series = read_thermal_series(log_path, log_read_options(source, lsb_per_dps));
  ThermalFit fit = fit_thermal(series, o, std::move(base));
  save_model(out, *fit.model);
  print_warnings(fit.report.warnings);
  // the page shows the fit's own one-second means against the curve
  fit_report(report, out, *fit.model, nullptr, nullptr, log_path, fit.report.warnings, "", &series);
  fmt::print(summary(), "{}: {}\n{}: thermal model, {} parameters\n{}", log_path, fit.report.text(), out,
             fit.model->parameter_count(), fit.model->summary());
}

}  // namespace

void add_fit(CLI::App& app) {
  struct Flags {
    std::string means, log, model = "linear", out, report;
    SegmentFlags seg;
    NnFlags nn;
    std::string degree;
    HandheldFlags hand;
    ThermalFlags thermal;
  };
  auto f = std::make_shared<Flags>();
  std::string models;
  for (const ModelType& t : model_types()) models += "\n  " + t.name + ": " + t.description;
  CLI::App* cmd =
      app.add_subcommand("fit", "Fit a compensation model to plateau means (or to the raw samples of a log)");
  auto* means = cmd->add_option("--means", f->means, "Plateau-means file (CSV) from gyrocal segment");
  auto* log = cmd->add_option("--log", f->log, "Or a calibration log, segmented first (see gyrocal segment)");
  means->excludes(log);
  cmd->add_option("--model", f->model, "Model to fit:" + models)->default_val("linear");
  cmd->add_option("--out", f->out, "Model file to write (JSON)")->required();
  cmd->add_option("--report", f->report, "Also write the HTML report of the fit (as gyrocal report)");
  add_segment_flags(cmd, f->seg);
  add_nn_flags(cmd, f->nn);
  add_handheld_flags(cmd, f->hand);
  auto* degree = cmd->add_option("--degree", f->degree,
                                 "Odd degree of the polynomial terms (--model poly; default 3); with --thermal, the "
                                 "thermal polynomial's (0 to 6, or auto)")
                     ->group("Polynomial (--model poly)");
  add_thermal_flags(cmd, f->thermal);
  auto* model_flag = cmd->get_option("--model");
  cmd->callback([f, degree, model_flag] {
    check_paths({f->means, f->log, f->seg.plan_path, f->hand.parts, f->thermal.base},
                {f->out, f->hand.intervals, f->report});
    if (f->thermal.thermal) {
      if (f->log.empty()) throw_usage("fit --thermal: give --log, the thermal session's log");
      if (!f->hand.procedure.empty() || model_flag->count() > 0)
        throw_usage("fit --thermal: the thermal fit takes no --procedure or --model; give the other model as --base");
      fit_thermal_verb(f->thermal, f->degree, f->log, f->seg, f->out, f->report);
      return;
    }
    if (!f->thermal.base.empty()) throw_usage("fit: --base goes with --thermal");
    if (!f->hand.procedure.empty()) {
      if (f->log.empty()) throw_usage("fit --procedure: give --log, the hand-held session's log");
      if (f->model != "linear") throw_usage("fit --procedure: the hand-held calibration fits --model linear only");
      fit_handheld_verb(f->hand, f->log, f->seg.source, f->seg.lsb_per_dps, f->seg.options.full_scale_dps, f->out,
                        f->report);
      return;
    }
    if (!f->hand.parts.empty() || !f->hand.intervals.empty() || f->hand.options.g_sensitivity)
      throw_usage("fit: --parts, --intervals and --g-sensitivity go with --procedure");
    const ModelType& type = find_model_type(f->model);
    Json settings = nn_settings(f->nn);
    if (type.name != "nn" && !settings.empty())
      throw_usage("fit: the network's flags (" + settings.begin().key() + " ...) apply to --model nn only");
    if (degree->count() > 0) {
      if (type.name != "poly") throw_usage("fit: --degree applies to --model poly (and --thermal) only");
      const std::vector<double> d = parse_number_list(f->degree, "--degree");
      if (d.size() != 1 || d[0] != std::floor(d[0])) throw_usage("fit: --degree takes one whole number");
      settings["degree"] = static_cast<long long>(d[0]);
    }
    // Bad network settings are usage errors before any file is read.
    const std::optional<NnSettings> nn_settings_read =
        type.name == "nn" ? std::optional<NnSettings>(NnSettings::from_json(settings)) : std::nullopt;
    if (f->means.empty() && f->log.empty()) throw_usage("fit: give --means (plateau means) or --log");
    FitData data;
    RateLog log;
    if (!f->means.empty())
      data.means = read_means(f->means);
    else if (!f->log.empty()) {
      // Only the network's raw samples need the log's rows, and only with the exact loss, a
      // random division or decimation in memory: otherwise the log is streamed, and read again for
      // the per-plateau statistics and the plots.
      const NnSettings* nn = nn_settings_read ? &*nn_settings_read : nullptr;
      const bool raw = nn && nn->samples == TrainingSamples::raw;
      const bool rows =
          raw && (nn->raw_loss != RawLoss::statistics || nn->divide != Division::plateau || nn->decimate != 1);
      // Held open while the log is read again: a pipe's bytes stay readable for every pass.
      std::shared_ptr<InputFile> held;
      if (raw && !rows) held = std::make_shared<InputFile>(f->log);
      data.means = segment_log_file(f->log, f->seg, rows ? &log : nullptr).table;
      if (rows) data.log = &log;
      if (held) {
        const LogReadOptions read = log_read_options(f->seg.source, f->seg.lsb_per_dps);
        data.replay_log = [path = f->log, read, held](const std::function<void(const RateLog&)>& visit) {
          LogReader reader(path, read);
          RateLog block;
          while (reader.next(block)) visit(block);
        };
      }
    }
    std::unique_ptr<Model> model;
    std::vector<std::string> notes;
    if (type.name == "nn") {
      NnFit fit = fit_nn(data, *nn_settings_read);
      save_model(f->out, *fit.model);
      if (!f->nn.no_plots && f->out != "-") {
        const auto p = std::filesystem::path(f->out);
        const std::string base = (p.parent_path() / p.stem()).string();
        const PlotResult plots = write_nn_plots(fit, base);
        if (!plots.note.empty()) warn(plots.note);
        for (const std::string& file : plots.files)
          if (file.ends_with(".png")) notes.push_back("plot: " + file);
      }
      model = std::move(fit.model);
    } else {
      model = type.fit(data, settings);
      save_model(f->out, *model);
    }
    const std::vector<std::string> plausibility = plausibility_warnings(*model, data.means);
    print_warnings(plausibility);
    fit_report(f->report, f->out, *model, &data.means, nullptr, f->means.empty() ? f->log : f->means, plausibility);
    fmt::print(summary(), "{}: {} model from {} plateaus, {} parameters\n{}", f->out, model->type(),
               data.means.rows.size(), model->parameter_count(), model->summary());
    for (const std::string& n : notes) fmt::print(summary(), "{}\n", n);
  });
}

}  // namespace gyrocal::cli
