#include <filesystem>
#include <fmt/format.h>

#include "common.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/models/model.hpp"
#include "gyrocal/report/nn_plots.hpp"

namespace gyrocal::cli {

namespace {

// The network's flags, collected into its settings only when given on the command line.
struct NnFlags {
  std::string hidden, trainer, divide, samples;
  std::uint64_t seed = 1;
  int restarts = 1, epochs = 1000, max_fail = 6;
  std::size_t decimate = 1;
  double goal = 0, min_grad = 1e-7, mu = 0.001, mu_dec = 0.1, mu_inc = 10, mu_max = 1e10, lr = 0.01, lr_inc = 1.05,
         lr_dec = 0.7, momentum = 0.9, max_perf_inc = 1.04, train_ratio = 0.7, val_ratio = 0.15, test_ratio = 0.15;
  bool no_plots = false;
  std::vector<std::pair<std::string, CLI::Option*>> given;
};

void add_nn_flags(CLI::App* cmd, NnFlags& f) {
  const std::string group = "Network (--model nn)";
  auto add = [&](const std::string& key, const std::string& flag, auto& value, const std::string& help) {
    CLI::Option* o = cmd->add_option(flag, value, help)->group(group);
    f.given.emplace_back(key, o);
  };
  add("hidden", "--hidden", f.hidden, "Hidden layer sizes, comma-separated (5: the paper's 3-5-3; 8,4: two layers)");
  add("trainer", "--trainer", f.trainer, "lm (Levenberg-Marquardt), gd (gradient descent) or gdx (momentum, adaptive rate)");
  add("seed", "--seed", f.seed, "Seed of the division and the first initialisation (default 1)");
  add("restarts", "--restarts", f.restarts, "Networks trained from successive seeds; the lowest validation error wins");
  add("divide", "--divide", f.divide, "random (samples, 70/15/15) or plateau (whole plateaus held out)");
  add("samples", "--samples", f.samples, "means (one sample per plateau, as the paper) or raw (every sample, needs --log)");
  add("decimate", "--decimate", f.decimate, "With --samples raw: keep every n-th sample");
  add("train_ratio", "--train-ratio", f.train_ratio, "Share of the training subset (default 0.70)");
  add("val_ratio", "--val-ratio", f.val_ratio, "Share of the validation subset (default 0.15)");
  add("test_ratio", "--test-ratio", f.test_ratio, "Share of the test subset (default 0.15)");
  add("epochs", "--epochs", f.epochs, "Most training epochs (default 1000)");
  add("goal", "--goal", f.goal, "Stop at this training MSE, scaled targets (default 0)");
  add("min_grad", "--min-grad", f.min_grad, "Stop below this gradient norm (default 1e-7)");
  add("max_fail", "--max-fail", f.max_fail, "Stop after this many epochs without a better validation error (default 6)");
  add("mu", "--mu", f.mu, "Levenberg-Marquardt: initial mu (default 0.001)");
  add("mu_dec", "--mu-dec", f.mu_dec, "mu factor after a successful step (default 0.1)");
  add("mu_inc", "--mu-inc", f.mu_inc, "mu factor after a failed step (default 10)");
  add("mu_max", "--mu-max", f.mu_max, "Stop when mu exceeds this (default 1e10)");
  add("lr", "--lr", f.lr, "Gradient descent: learning rate (default 0.01)");
  add("lr_inc", "--lr-inc", f.lr_inc, "gdx: learning-rate factor after an improvement (default 1.05)");
  add("lr_dec", "--lr-dec", f.lr_dec, "gdx: learning-rate factor after too large a rise (default 0.7)");
  add("momentum", "--momentum", f.momentum, "gdx: momentum constant (default 0.9)");
  add("max_perf_inc", "--max-perf-inc", f.max_perf_inc, "gdx: largest accepted rise of the training error (default 1.04)");
  cmd->add_flag("--no-plots", f.no_plots, "Do not write the regression and performance plots")->group(group);
}

Json nn_settings(const NnFlags& f) {
  Json s = Json::object();
  for (const auto& [key, option] : f.given) {
    if (option->count() == 0) continue;
    if (key == "hidden") {
      Json sizes = Json::array();
      for (double v : parse_number_list(f.hidden, "--hidden")) {
        if (v != std::floor(v)) throw_usage("--hidden: expected whole numbers of units, such as 5 or 8,4");
        sizes.push_back(static_cast<long long>(v));
      }
      s["hidden"] = sizes;
    } else if (key == "trainer") s[key] = f.trainer;
    else if (key == "divide") s[key] = f.divide;
    else if (key == "samples") s[key] = f.samples;
    else if (key == "seed") s[key] = f.seed;
    else if (key == "restarts") s[key] = f.restarts;
    else if (key == "decimate") s[key] = f.decimate;
    else if (key == "epochs") s[key] = f.epochs;
    else if (key == "max_fail") s[key] = f.max_fail;
    else s[key] = std::stod(option->as<std::string>());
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
  CLI::App* cmd = app.add_subcommand("fit", "Fit a compensation model to plateau means (or to the raw samples of a log)");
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
    const ModelType& type = find_model_type(f->model);
    FitData data;
    RateLog log;
    if (!f->means.empty()) data.means = read_means(f->means);
    else if (!f->log.empty()) {
      data.means = segment_log_file(f->log, f->seg, &log).table;
      data.log = &log;
    } else throw_usage("fit: give --means (plateau means) or --log");
    Json settings = nn_settings(f->nn);
    if (type.name != "nn" && !settings.empty())
      throw_usage("fit: the network's flags (" + settings.begin().key() + " ...) apply to --model nn only");
    if (degree->count() > 0) {
      if (type.name != "poly") throw_usage("fit: --degree applies to --model poly only");
      settings["degree"] = f->degree;
    }
    std::unique_ptr<Model> model;
    std::vector<std::string> notes;
    if (type.name == "nn") {
      NnFit fit = fit_nn(data, NnSettings::from_json(settings));
      save_model(f->out, *fit.model);
      if (!f->nn.no_plots) {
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
    fmt::print("{}: {} model from {} plateaus, {} parameters\n{}", f->out, model->type(), data.means.rows.size(),
               model->parameter_count(), model->summary());
    for (const std::string& n : notes) fmt::print("{}\n", n);
  });
}

}  // namespace gyrocal::cli
