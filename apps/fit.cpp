#include <charconv>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <optional>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/report/nn_plots.hpp"

#include "common.hpp"

namespace gyrocal::cli {

namespace {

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

}  // namespace

void add_fit(CLI::App& app) {
  struct Flags {
    std::string means, log, model = "linear", out;
    SegmentFlags seg;
    NnFlags nn;
    int degree = 3;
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
  add_segment_flags(cmd, f->seg);
  add_nn_flags(cmd, f->nn);
  auto* degree = cmd->add_option("--degree", f->degree, "Odd degree of the polynomial terms (--model poly; default 3)")
                     ->group("Polynomial (--model poly)");
  cmd->callback([f, degree] {
    check_paths({f->means, f->log, f->seg.plan_path}, {f->out});
    const ModelType& type = find_model_type(f->model);
    Json settings = nn_settings(f->nn);
    if (type.name != "nn" && !settings.empty())
      throw_usage("fit: the network's flags (" + settings.begin().key() + " ...) apply to --model nn only");
    if (degree->count() > 0) {
      if (type.name != "poly") throw_usage("fit: --degree applies to --model poly only");
      settings["degree"] = f->degree;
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
      data.means = segment_log_file(f->log, f->seg, &log).table;
      data.log = &log;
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
    print_warnings(plausibility_warnings(*model, data.means));
    fmt::print(summary(), "{}: {} model from {} plateaus, {} parameters\n{}", f->out, model->type(),
               data.means.rows.size(), model->parameter_count(), model->summary());
    for (const std::string& n : notes) fmt::print(summary(), "{}\n", n);
  });
}

}  // namespace gyrocal::cli
