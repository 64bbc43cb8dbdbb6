#include "gyrocal/models/nn.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <numeric>
#include <set>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/random.hpp"

namespace gyrocal {

// ---------------------------------------------------------------- settings

NnSettings NnSettings::from_json(const Json& j) {
  NnSettings s;
  if (j.is_null()) return s;
  if (!j.is_object()) throw_usage("network settings: expected an object");
  static const std::set<std::string> known = {"hidden", "trainer", "seed", "restarts", "divide", "samples", "decimate",
                                              "train_ratio", "val_ratio", "test_ratio", "epochs", "goal", "min_grad",
                                              "max_fail", "mu", "mu_dec", "mu_inc", "mu_max", "lr", "lr_inc", "lr_dec",
                                              "momentum", "max_perf_inc", "threads"};
  for (const auto& [key, value] : j.items())
    if (!known.count(key)) throw_usage("network settings: unknown setting '" + key + "'");
  auto number = [&](const char* key, double& out) {
    if (!j.contains(key)) return;
    if (!j[key].is_number()) throw_usage(std::string("network settings: ") + key + ": expected a number");
    out = j[key].get<double>();
  };
  auto integer = [&](const char* key, auto& out) {
    if (!j.contains(key)) return;
    if (!j[key].is_number_integer()) throw_usage(std::string("network settings: ") + key + ": expected an integer");
    out = j[key].get<std::remove_reference_t<decltype(out)>>();
  };
  if (j.contains("hidden")) {
    s.hidden.clear();
    const Json& h = j["hidden"];
    if (!h.is_array() || h.empty()) throw_usage("--hidden: expected one or more layer sizes, such as 5 or 8,4");
    for (const Json& v : h) {
      if (!v.is_number_integer() || v.get<long long>() < 1)
        throw_usage("--hidden: every hidden layer needs at least 1 unit");
      s.hidden.push_back(v.get<int>());
    }
  }
  if (j.contains("trainer")) s.train.trainer = parse_trainer(j["trainer"].get<std::string>());
  integer("seed", s.seed);
  integer("restarts", s.restarts);
  if (j.contains("divide")) s.divide = j["divide"].get<std::string>();
  if (j.contains("samples")) s.samples = j["samples"].get<std::string>();
  integer("decimate", s.decimate);
  number("train_ratio", s.train_ratio);
  number("val_ratio", s.val_ratio);
  number("test_ratio", s.test_ratio);
  integer("epochs", s.train.max_epochs);
  number("goal", s.train.goal_mse);
  number("min_grad", s.train.min_gradient);
  integer("max_fail", s.train.max_fail);
  number("mu", s.train.mu);
  number("mu_dec", s.train.mu_dec);
  number("mu_inc", s.train.mu_inc);
  number("mu_max", s.train.mu_max);
  number("lr", s.train.learning_rate);
  number("lr_inc", s.train.lr_inc);
  number("lr_dec", s.train.lr_dec);
  number("momentum", s.train.momentum);
  number("max_perf_inc", s.train.max_perf_inc);
  integer("threads", s.train.threads);
  if (s.restarts < 1) throw_usage("--restarts must be >= 1");
  if (s.divide != "random" && s.divide != "plateau") throw_usage("--divide: expected random or plateau");
  if (s.samples != "means" && s.samples != "raw") throw_usage("--samples: expected means or raw");
  if (s.decimate < 1) throw_usage("--decimate must be >= 1");
  if (!(s.train_ratio > 0) || s.val_ratio < 0 || s.test_ratio < 0 ||
      std::abs(s.train_ratio + s.val_ratio + s.test_ratio - 1.0) > 1e-9)
    throw_usage("the division ratios must be >= 0 (training > 0) and add up to 1");
  s.train.check();
  return s;
}

Json NnSettings::to_json() const {
  return {{"hidden", hidden},
          {"trainer", to_string(train.trainer)},
          {"seed", seed},
          {"restarts", restarts},
          {"divide", divide},
          {"samples", samples},
          {"decimate", decimate},
          {"train_ratio", train_ratio},
          {"val_ratio", val_ratio},
          {"test_ratio", test_ratio},
          {"epochs", train.max_epochs},
          {"goal", train.goal_mse},
          {"min_grad", train.min_gradient},
          {"max_fail", train.max_fail},
          {"mu", train.mu},
          {"mu_dec", train.mu_dec},
          {"mu_inc", train.mu_inc},
          {"mu_max", train.mu_max},
          {"lr", train.learning_rate},
          {"lr_inc", train.lr_inc},
          {"lr_dec", train.lr_dec},
          {"momentum", train.momentum},
          {"max_perf_inc", train.max_perf_inc}};
}

// ---------------------------------------------------------------- model

NnModel::NnModel(Network net, MinMaxScaling input, MinMaxScaling target)
    : net_(std::move(net)), input_(std::move(input)), target_(std::move(target)) {
  if (net_.sizes().front() != 3 || net_.sizes().back() != 3)
    throw Error("a gyro compensation network has 3 inputs and 3 outputs");
}

Eigen::Vector3d NnModel::rate_dps(const Eigen::Vector3d& raw_dps) const {
  return target_.from_unit(net_.forward(input_.to_unit(raw_dps)));
}

void NnModel::rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n) const {
  // Each sample is independent: large batches are split over the cores (same numbers either way).
  auto run = [&](std::size_t begin, std::size_t end) {
    constexpr std::size_t chunk = 4096;
    Eigen::MatrixXd X;
    for (std::size_t first = begin; first < end; first += chunk) {
      const std::size_t m = std::min(chunk, end - first);
      X.resize(3, static_cast<Eigen::Index>(m));
      for (int i = 0; i < 3; ++i) {
        const double lo = input_.min[i], range = input_.max[i] - input_.min[i];
        for (std::size_t r = 0; r < m; ++r)
          X(i, static_cast<Eigen::Index>(r)) = range > 0 ? 2.0 * (in[i][first + r] - lo) / range - 1.0 : 0.0;
      }
      const Eigen::MatrixXd Y = net_.forward_batch(X);
      for (int i = 0; i < 3; ++i) {
        const double lo = target_.min[i], half = 0.5 * (target_.max[i] - target_.min[i]);
        for (std::size_t r = 0; r < m; ++r) out[i][first + r] = lo + (Y(i, static_cast<Eigen::Index>(r)) + 1.0) * half;
      }
    }
  };
  const std::size_t parts = n >= (std::size_t(1) << 16) ? thread_count() : 1;
  parallel_for(parts, static_cast<unsigned>(parts), [&](std::size_t k) {
    const auto [first, last] = chunk_bounds(n, parts, k);
    run(first, last);
  });
}

Json NnModel::to_json() const {
  Json doc = {{"format", format_tag("model", 1)},
              {"type", "nn"},
              {"layers", net_.to_json()},
              {"input_scaling_dps", input_.to_json()},
              {"target_scaling_dps", target_.to_json()}};
  if (!training.epochs.empty()) {
    Json t = training.to_json();
    t["settings"] = settings.to_json();
    t["division"] = {{"train", train_count}, {"validation", val_count}, {"test", test_count}};
    t["restart_best_val_mse"] = restart_best_val_mse;
    doc["training"] = t;
  }
  return doc;
}

std::string NnModel::summary() const {
  std::string sizes;
  for (int s : net_.sizes()) {
    if (!sizes.empty()) sizes.push_back('-');
    sizes.append(std::to_string(s));
  }
  std::string s = fmt::format("neural network {} (tanh hidden, linear output), {} weights\n", sizes, parameter_count());
  if (!training.epochs.empty()) {
    const EpochRecord& best = training.epochs[static_cast<std::size_t>(training.best_epoch)];
    s += fmt::format("  trained with {} on {} {} ({} train / {} validation / {} test, divided by {})\n",
                     to_string(settings.train.trainer), train_count + val_count + test_count,
                     settings.samples == "raw" ? "raw samples" : "plateau means", train_count, val_count, test_count,
                     settings.divide);
    s += fmt::format("  stopped after {} epochs: {}; best validation epoch {}\n",
                     training.epochs.back().epoch, training.stop_reason, training.best_epoch);
    s += fmt::format("  MSE at the best epoch (scaled targets): train {:.3g}, validation {:.3g}, test {:.3g}\n",
                     best.train_mse, best.val_mse, best.test_mse);
    if (restart_best_val_mse.size() > 1) {
      s += "  restarts (best validation MSE):";
      for (double v : restart_best_val_mse) s += fmt::format(" {:.3g}", v);
      s += "\n";
    }
  }
  return s;
}

std::unique_ptr<Model> NnModel::read(const Json& doc, const std::string& source) {
  const JsonObject o(doc, source);
  Network net = Network::from_json(o.array("layers"), source);
  if (net.sizes().front() != 3 || net.sizes().back() != 3) o.fail("layers", "3 inputs and 3 outputs");
  auto model = std::make_unique<NnModel>(std::move(net), MinMaxScaling::from_json(o.object("input_scaling_dps"), 3),
                                         MinMaxScaling::from_json(o.object("target_scaling_dps"), 3));
  if (o.has("training")) {
    const JsonObject t = o.object("training");
    model->training = TrainSummary::from_json(t);
    model->settings = NnSettings::from_json(t.raw().at("settings"));
    const JsonObject div = t.object("division");
    model->train_count = static_cast<std::size_t>(div.integer("train"));
    model->val_count = static_cast<std::size_t>(div.integer("validation"));
    model->test_count = static_cast<std::size_t>(div.integer("test"));
    for (const Json& v : t.array("restart_best_val_mse")) model->restart_best_val_mse.push_back(v.get<double>());
  }
  return model;
}

// ---------------------------------------------------------------- fitting

namespace {

// 0 train, 1 validation, 2 test for each of n units, in the proportions asked, in a random order.
std::vector<int> divide_units(std::size_t n, const NnSettings& s, Rng& rng) {
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  for (std::size_t i = n; i > 1; --i) std::swap(order[i - 1], order[static_cast<std::size_t>(rng.uniform() * i)]);
  const std::size_t n_val = static_cast<std::size_t>(std::llround(s.val_ratio * static_cast<double>(n)));
  const std::size_t n_test = static_cast<std::size_t>(std::llround(s.test_ratio * static_cast<double>(n)));
  if (s.val_ratio > 0 && n_val == 0)
    throw_usage(fmt::format("the validation subset is empty: {:g} of {} units rounds to none", s.val_ratio, n));
  if (s.test_ratio > 0 && n_test == 0)
    throw_usage(fmt::format("the test subset is empty: {:g} of {} units rounds to none", s.test_ratio, n));
  if (n_val + n_test >= n)
    throw_usage(fmt::format("the training subset is empty: {} units are too few to divide", n));
  std::vector<int> subset(n, 0);
  for (std::size_t k = 0; k < n; ++k) subset[order[k]] = k < n - n_val - n_test ? 0 : (k < n - n_test ? 1 : 2);
  return subset;
}

}  // namespace

NnFit fit_nn(const FitData& data, const NnSettings& s) {
  const PlateauTable& means = data.means;
  if (means.rows.empty()) throw Error("no plateaus to train the network on");
  // Samples (3 x N, deg/s) and the plateau each belongs to.
  std::vector<Eigen::Vector3d> raw, target;
  std::vector<std::size_t> plateau_of;
  if (s.samples == "means") {
    for (std::size_t k = 0; k < means.rows.size(); ++k) {
      raw.push_back(means.rows[k].raw_dps);
      target.push_back(means.rows[k].true_dps);
      plateau_of.push_back(k);
    }
  } else {
    if (!data.log) throw_usage("--samples raw needs the log (fit --log), not a plateau-means file");
    const RateLog& log = *data.log;
    const auto& t = log.t_s();
    std::size_t kept = 0;
    for (std::size_t k = 0; k < means.rows.size(); ++k) {
      const Plateau& p = means.rows[k];
      if (!std::isfinite(p.t_start_s)) throw Error("plateau " + std::to_string(k + 1) + " has no time span");
      const auto a = std::lower_bound(t.begin(), t.end(), p.t_start_s) - t.begin();
      const auto b = std::upper_bound(t.begin(), t.end(), p.t_end_s) - t.begin();
      for (auto r = a; r < b; ++r, ++kept) {
        if (kept % s.decimate != 0) continue;
        const std::size_t i = static_cast<std::size_t>(r);
        raw.emplace_back(log.raw_dps(0)[i], log.raw_dps(1)[i], log.raw_dps(2)[i]);
        target.push_back(p.true_dps);
        plateau_of.push_back(k);
      }
    }
  }
  const std::size_t n = raw.size();
  Rng rng(s.seed, 202);
  std::vector<int> subset;
  if (s.divide == "plateau") {
    const std::vector<int> by_plateau = divide_units(means.rows.size(), s, rng);
    for (std::size_t i = 0; i < n; ++i) subset.push_back(by_plateau[plateau_of[i]]);
  } else {
    subset = divide_units(n, s, rng);
  }
  NnFit fit;
  fit.raw_dps.resize(3, static_cast<Eigen::Index>(n));
  fit.true_dps.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    fit.raw_dps.col(static_cast<Eigen::Index>(i)) = raw[i];
    fit.true_dps.col(static_cast<Eigen::Index>(i)) = target[i];
  }
  fit.subset = subset;
  // Scaling from the training subset's ranges.
  std::vector<Eigen::Index> train_cols;
  for (std::size_t i = 0; i < n; ++i)
    if (subset[i] == 0) train_cols.push_back(static_cast<Eigen::Index>(i));
  Eigen::MatrixXd train_raw(3, static_cast<Eigen::Index>(train_cols.size())), train_true(3, train_raw.cols());
  for (std::size_t c = 0; c < train_cols.size(); ++c) {
    train_raw.col(static_cast<Eigen::Index>(c)) = fit.raw_dps.col(train_cols[c]);
    train_true.col(static_cast<Eigen::Index>(c)) = fit.true_dps.col(train_cols[c]);
  }
  const MinMaxScaling in = MinMaxScaling::fit(train_raw), out = MinMaxScaling::fit(train_true);
  TrainingData d;
  d.inputs.resize(3, static_cast<Eigen::Index>(n));
  d.targets.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    d.inputs.col(static_cast<Eigen::Index>(i)) = in.to_unit(raw[i]);
    d.targets.col(static_cast<Eigen::Index>(i)) = out.to_unit(target[i]);
  }
  d.subset = subset;

  std::vector<int> sizes = {3};
  sizes.insert(sizes.end(), s.hidden.begin(), s.hidden.end());
  sizes.push_back(3);
  std::unique_ptr<NnModel> best;
  std::vector<double> restart_scores;
  for (int r = 0; r < s.restarts; ++r) {
    Network net(sizes);
    net.initialise(s.seed + static_cast<std::uint64_t>(r));
    TrainSummary summary = train(net, d, s.train);
    restart_scores.push_back(summary.best_val_mse);
    if (!best || summary.best_val_mse < best->training.best_val_mse) {
      best = std::make_unique<NnModel>(std::move(net), in, out);
      best->training = std::move(summary);
    }
  }
  fit.scaled = std::move(d);
  best->settings = s;
  best->restart_best_val_mse = restart_scores;
  best->train_count = fit.scaled.count(0);
  best->val_count = fit.scaled.count(1);
  best->test_count = fit.scaled.count(2);
  fit.model = std::move(best);
  return fit;
}

ModelType nn_model_type() {
  return {"nn", "the paper's back-propagation network: 3 inputs, tanh hidden layer(s) (--hidden 5), 3 linear outputs",
          [](const FitData& data, const Json& settings) -> std::unique_ptr<Model> {
            return std::move(fit_nn(data, NnSettings::from_json(settings)).model);
          },
          &NnModel::read};
}

}  // namespace gyrocal
