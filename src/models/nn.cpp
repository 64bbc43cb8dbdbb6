#include "gyrocal/models/nn.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <numeric>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/random.hpp"

#include "vector_kernels.hpp"

namespace gyrocal {

// ---------------------------------------------------------------- settings

namespace {

constexpr EnumTable<Division, 2> kDivisions{"division",
                                            {{{Division::random, "random"}, {Division::plateau, "plateau"}}}};
constexpr EnumTable<TrainingSamples, 2> kSamples{"training samples",
                                                 {{{TrainingSamples::means, "means"}, {TrainingSamples::raw, "raw"}}}};

constexpr EnumTable<RawLoss, 2> kRawLosses{"raw loss",
                                           {{{RawLoss::statistics, "statistics"}, {RawLoss::exact, "exact"}}}};

using Kind = NnSettingSpec::Kind;

// A setting held in a member reached through `member` (a function of NnSettings& returning a
// reference), of the JSON type T.
template <class T, class Member>
NnSettingSpec spec(std::string key, std::string help, Kind kind, Member member) {
  NnSettingSpec s;
  s.key = std::move(key);
  s.help = std::move(help);
  s.kind = kind;
  s.get = [member](const NnSettings& n) { return Json(member(n)); };
  s.set = [member](NnSettings& n, const Json& v) { member(n) = v.get<T>(); };
  return s;
}

// A setting that is one of an enum's names, read and written through its table; a name that is
// none of them is a usage Error naming the flag.
template <class E, std::size_t N, class Member>
NnSettingSpec named_spec(std::string key, std::string help, const EnumTable<E, N>& table, Member member) {
  NnSettingSpec s;
  s.key = std::move(key);
  s.help = std::move(help);
  s.kind = Kind::text;
  s.get = [&table, member](const NnSettings& n) { return Json(std::string(table.name(member(n)))); };
  s.set = [&table, member, flag = s.flag()](NnSettings& n, const Json& v) {
    const auto value = table.find(v.get<std::string>());
    if (!value) throw_usage(flag + ": expected " + table.expected());
    member(n) = *value;
  };
  return s;
}

std::vector<NnSettingSpec> make_specs() {
  std::vector<NnSettingSpec> t;
  t.push_back(spec<std::vector<int>>(
      "hidden", "Hidden layer sizes, comma-separated (5: the paper's 3-5-3; 8,4: two layers)", Kind::sizes,
      [](auto& s) -> auto& { return s.hidden; }));
  t.push_back(named_spec(
      "trainer", "lm (Levenberg-Marquardt), gd (gradient descent) or gdx (momentum, adaptive rate)", kTrainers,
      [](auto& s) -> auto& { return s.train.trainer; }));
  t.push_back(spec<std::uint64_t>(
      "seed", "Seed of the division and the first initialisation", Kind::integer,
      [](auto& s) -> auto& { return s.seed; }));
  t.push_back(spec<int>(
      "restarts", "Networks trained from successive seeds; the lowest validation error wins", Kind::integer,
      [](auto& s) -> auto& { return s.restarts; }));
  t.push_back(named_spec(
      "divide", "random (samples, 70/15/15) or plateau (whole plateaus held out)", kDivisions,
      [](auto& s) -> auto& { return s.divide; }));
  t.push_back(named_spec(
      "samples", "means (one sample per plateau, as the paper) or raw (every sample, needs --log)", kSamples,
      [](auto& s) -> auto& { return s.samples; }));
  t.push_back(named_spec(
      "raw_loss",
      "With --samples raw: statistics (each plateau's samples of each subset as their count, mean and "
      "covariance; the per-sample error to the third order of the noise) or exact (every sample in every epoch)",
      kRawLosses, [](auto& s) -> auto& { return s.raw_loss; }));
  t.push_back(spec<std::size_t>(
      "decimate", "With --samples raw: keep every n-th sample", Kind::integer,
      [](auto& s) -> auto& { return s.decimate; }));
  t.push_back(spec<double>(
      "train_ratio", "Share of the training subset", Kind::real, [](auto& s) -> auto& { return s.train_ratio; }));
  t.push_back(spec<double>(
      "val_ratio", "Share of the validation subset", Kind::real, [](auto& s) -> auto& { return s.val_ratio; }));
  t.push_back(spec<double>(
      "test_ratio", "Share of the test subset", Kind::real, [](auto& s) -> auto& { return s.test_ratio; }));
  t.push_back(spec<int>(
      "epochs", "Most training epochs", Kind::integer, [](auto& s) -> auto& { return s.train.max_epochs; }));
  t.push_back(spec<double>(
      "goal", "Stop at this training MSE, scaled targets", Kind::real,
      [](auto& s) -> auto& { return s.train.goal_mse; }));
  t.push_back(spec<double>(
      "min_grad", "Stop below this gradient norm", Kind::real, [](auto& s) -> auto& { return s.train.min_gradient; }));
  t.push_back(spec<int>(
      "max_fail", "Stop after this many epochs without a better validation error", Kind::integer,
      [](auto& s) -> auto& { return s.train.max_fail; }));
  t.push_back(spec<double>(
      "mu", "Levenberg-Marquardt: initial mu", Kind::real, [](auto& s) -> auto& { return s.train.mu; }));
  t.push_back(spec<double>(
      "mu_dec", "mu factor after a successful step", Kind::real, [](auto& s) -> auto& { return s.train.mu_dec; }));
  t.push_back(spec<double>(
      "mu_inc", "mu factor after a failed step", Kind::real, [](auto& s) -> auto& { return s.train.mu_inc; }));
  t.push_back(spec<double>(
      "mu_max", "Stop when mu exceeds this", Kind::real, [](auto& s) -> auto& { return s.train.mu_max; }));
  t.push_back(spec<double>(
      "lr", "Gradient descent: learning rate", Kind::real, [](auto& s) -> auto& { return s.train.learning_rate; }));
  t.push_back(spec<double>(
      "lr_inc", "gdx: learning-rate factor after an improvement", Kind::real,
      [](auto& s) -> auto& { return s.train.lr_inc; }));
  t.push_back(spec<double>(
      "lr_dec", "gdx: learning-rate factor after too large a rise", Kind::real,
      [](auto& s) -> auto& { return s.train.lr_dec; }));
  t.push_back(spec<double>(
      "momentum", "gdx: momentum constant", Kind::real, [](auto& s) -> auto& { return s.train.momentum; }));
  t.push_back(spec<double>(
      "max_perf_inc", "gdx: largest accepted rise of the training error", Kind::real,
      [](auto& s) -> auto& { return s.train.max_perf_inc; }));
  NnSettingSpec threads = spec<unsigned>(
      "threads",
      "Threads of the training (0: every core; the result does not "
      "depend on it)",
      Kind::integer, [](auto& s) -> auto& { return s.train.threads; });
  threads.saved = false;
  threads.on_command_line = false;
  t.push_back(threads);
  return t;
}

}  // namespace

std::string to_string(Division d) { return std::string(kDivisions.name(d)); }
std::string to_string(TrainingSamples s) { return std::string(kSamples.name(s)); }
std::string to_string(RawLoss l) { return std::string(kRawLosses.name(l)); }

const std::vector<NnSettingSpec>& nn_setting_specs() {
  static const std::vector<NnSettingSpec> specs = make_specs();
  return specs;
}

std::string NnSettingSpec::flag() const {
  std::string f = "--" + key;
  std::replace(f.begin(), f.end(), '_', '-');
  return f;
}

std::string NnSettingSpec::default_text() const {
  const Json v = get(NnSettings{});
  if (kind == Kind::real) return fmt::format("{:g}", v.get<double>());
  if (kind == Kind::text) return v.get<std::string>();
  if (kind == Kind::sizes) {
    std::string out;
    for (const Json& n : v) {
      if (!out.empty()) out += ',';
      out += n.dump();
    }
    return out;
  }
  return v.dump();
}

void NnSettings::validate() const {
  if (restarts < 1 || restarts > 10000) throw_usage("--restarts must be from 1 to 10000");
  if (decimate < 1) throw_usage("--decimate must be >= 1");
  if (!(train_ratio > 0) || val_ratio < 0 || test_ratio < 0 ||
      std::abs(train_ratio + val_ratio + test_ratio - 1.0) > 1e-9)
    throw_usage("the division ratios must be >= 0 (training > 0) and add up to 1");
  train.validate();
}

NnSettings NnSettings::from_json(const Json& j) {
  NnSettings s;
  if (j.is_null()) return s;
  if (!j.is_object()) throw_usage("network settings: expected an object");
  const std::vector<NnSettingSpec>& specs = nn_setting_specs();
  for (const auto& item : j.items()) {
    const std::string& key = item.key();
    if (std::none_of(specs.begin(), specs.end(), [&](const NnSettingSpec& p) { return p.key == key; }))
      throw_usage("network settings: unknown setting '" + key + "'");
  }
  for (const NnSettingSpec& p : specs) {
    if (!j.contains(p.key)) continue;
    const Json& v = j[p.key];
    switch (p.kind) {
      case Kind::real:
        if (!v.is_number()) throw_usage("network settings: " + p.key + ": expected a number");
        break;
      case Kind::integer:
        if (!v.is_number_integer() || (!v.is_number_unsigned() && v.get<long long>() < 0))
          throw_usage("network settings: " + p.key + ": expected a whole number >= 0");
        break;
      case Kind::text:
        if (!v.is_string()) throw_usage("network settings: " + p.key + ": expected a name");
        break;
      case Kind::sizes:
        if (!v.is_array() || v.empty()) throw_usage("--hidden: expected one or more layer sizes, such as 5 or 8,4");
        if (v.size() > kMaxHiddenLayers)
          throw_usage(fmt::format("--hidden: at most {} hidden layers", kMaxHiddenLayers));
        for (const Json& n : v)
          if (!n.is_number_integer() || n.get<long long>() < 1 || n.get<long long>() > kMaxLayerUnits)
            throw_usage(fmt::format("--hidden: every hidden layer needs 1 to {} units", kMaxLayerUnits));
        break;
    }
    p.set(s, v);
  }
  s.validate();
  return s;
}

Json NnSettings::to_json() const {
  Json out = Json::object();
  for (const NnSettingSpec& p : nn_setting_specs())
    if (p.saved) out[p.key] = p.get(*this);
  return out;
}

// ---------------------------------------------------------------- model

NnModel::NnModel(Network net, MinMaxScaling input, MinMaxScaling target)
    : net_(std::move(net)), input_(std::move(input)), target_(std::move(target)) {
  if (net_.sizes().front() != 3 || net_.sizes().back() != 3)
    throw Error("a gyro compensation network has 3 inputs and 3 outputs");
  if (input_.min.size() != 3 || input_.max.size() != 3 || target_.min.size() != 3 || target_.max.size() != 3)
    throw Error("a gyro compensation network has scalings of 3 components");
  if (net_.sizes().size() == 3)
    folded_ = std::make_shared<const internal::FoldedNetwork>(
        internal::fold_network(net_.parameters().data(), net_.sizes()[1], input_.min.data(), input_.max.data(),
                               target_.min.data(), target_.max.data()));
}

Eigen::Vector3d NnModel::rate_dps(const Eigen::Vector3d& raw_dps) const {
  if (!folded_) return target_.from_unit(net_.forward(input_.to_unit(raw_dps)));
  Eigen::Vector3d rate;
  const double* in[3] = {&raw_dps[0], &raw_dps[1], &raw_dps[2]};
  double* out[3] = {&rate[0], &rate[1], &rate[2]};
  internal::predict_folded(*folded_, in, out, 1, internal::best_vector_path());
  return rate;
}

void NnModel::rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned threads) const {
  // Each sample is independent: large batches are split over the cores allowed (the same numbers
  // either way).
  const std::size_t parts = n >= (std::size_t(1) << 16) ? thread_count(threads) : 1;
  if (folded_) {
    const internal::VectorPath path = internal::best_vector_path();
    parallel_for(parts, static_cast<unsigned>(parts), [&](std::size_t k) {
      const auto [first, last] = chunk_bounds(n, parts, k);
      const double* x[3] = {in[0] + first, in[1] + first, in[2] + first};
      double* y[3] = {out[0] + first, out[1] + first, out[2] + first};
      internal::predict_folded(*folded_, x, y, last - first, path);
    });
    return;
  }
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
  parallel_for(parts, static_cast<unsigned>(parts), [&](std::size_t k) {
    const auto [first, last] = chunk_bounds(n, parts, k);
    run(first, last);
  });
}

Json NnModel::to_json() const {
  Json doc = {{"format", format_tag("model", 1)},
              {"type", kType},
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
                     settings.samples == TrainingSamples::means ? "plateau means"
                     : settings.raw_loss == RawLoss::statistics ? "raw samples (as per-plateau statistics)"
                                                                : "raw samples",
                     train_count, val_count, test_count, to_string(settings.divide));
    s += fmt::format("  stopped after {} epochs: {}; best validation epoch {}\n", training.epochs.back().epoch,
                     training.stop_text(), training.best_epoch);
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
    try {  // settings are flags' words; in a file a bad one is bad data
      model->settings = NnSettings::from_json(t.object("settings").raw());
    } catch (const Error& e) {
      throw_at(source, 0, std::string("training.settings: ") + e.what());
    }
    const JsonObject div = t.object("division");
    constexpr std::size_t kMaxCount = std::size_t{1} << 48;
    model->train_count = div.count("train", kMaxCount);
    model->val_count = div.count("validation", kMaxCount);
    model->test_count = div.count("test", kMaxCount);
    model->restart_best_val_mse = t.numbers("restart_best_val_mse");
  }
  return model;
}

// ---------------------------------------------------------------- fitting

namespace {

// 0 train, 1 validation, 2 test for each of n units, in the proportions asked, in a random order.
// A division that leaves a subset empty: with fewer than 10 units the data are too few (bad data,
// reported against source); with more, the ratios asked for are too small (bad usage).
[[noreturn]] void empty_subset(std::size_t n, const std::string& source, const std::string& message) {
  if (n < 10) throw_at(source, 0, message + " (too few plateaus or samples to divide)");
  throw_usage(message);
}

std::vector<int> divide_units(std::size_t n, const NnSettings& s, Rng& rng, const std::string& source) {
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  for (std::size_t i = n; i > 1; --i) std::swap(order[i - 1], order[static_cast<std::size_t>(rng.uniform() * i)]);
  const std::size_t n_val = static_cast<std::size_t>(std::llround(s.val_ratio * static_cast<double>(n)));
  const std::size_t n_test = static_cast<std::size_t>(std::llround(s.test_ratio * static_cast<double>(n)));
  if (s.val_ratio > 0 && n_val == 0)
    empty_subset(n, source,
                 fmt::format("the validation subset is empty: {:g} of {} units rounds to none", s.val_ratio, n));
  if (s.test_ratio > 0 && n_test == 0)
    empty_subset(n, source, fmt::format("the test subset is empty: {:g} of {} units rounds to none", s.test_ratio, n));
  if (n_val + n_test >= n)
    empty_subset(n, source, fmt::format("the training subset is empty: {} units are too few to divide", n));
  std::vector<int> subset(n, 0);
  for (std::size_t k = 0; k < n; ++k) subset[order[k]] = k < n - n_val - n_test ? 0 : (k < n - n_test ? 1 : 2);
  return subset;
}

// The samples the network trains on, as columns (deg/s), and the plateau of each: the plateau
// means, or every decimate-th raw sample of the log inside a plateau, filled in one pass.
struct Samples {
  Eigen::MatrixXd raw, target;  // 3 x N
  std::vector<std::size_t> plateau_of;
};

Samples gather_samples(const FitData& data, const NnSettings& s) {
  const PlateauTable& means = data.means;
  Samples out;
  if (s.samples == TrainingSamples::means) {
    const auto n = static_cast<Eigen::Index>(means.rows.size());
    out.raw.resize(3, n);
    out.target.resize(3, n);
    for (Eigen::Index k = 0; k < n; ++k) {
      out.raw.col(k) = means.rows[static_cast<std::size_t>(k)].raw_dps;
      out.target.col(k) = means.rows[static_cast<std::size_t>(k)].true_dps;
      out.plateau_of.push_back(static_cast<std::size_t>(k));
    }
    return out;
  }
  if (!data.log) throw_usage("--samples raw needs the log (fit --log), not a plateau-means file");
  const RateLog& log = *data.log;
  const auto& t = log.t_s();
  std::vector<std::pair<std::size_t, std::size_t>> rows(means.rows.size());  // each plateau's [a, b)
  std::size_t kept = 0, n = 0;
  for (std::size_t k = 0; k < means.rows.size(); ++k) {
    const Plateau& p = means.rows[k];
    if (!std::isfinite(p.t_start_s)) throw Error("plateau " + std::to_string(k + 1) + " has no time span");
    rows[k] = {static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), p.t_start_s) - t.begin()),
               static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), p.t_end_s) - t.begin())};
    const std::size_t count = rows[k].second - std::min(rows[k].first, rows[k].second);
    // Samples kept + 1 .. kept + count of the running count; those at multiples of decimate stay.
    n += (kept + count + s.decimate - 1) / s.decimate - (kept + s.decimate - 1) / s.decimate;
    kept += count;
  }
  out.raw.resize(3, static_cast<Eigen::Index>(n));
  out.target.resize(3, static_cast<Eigen::Index>(n));
  out.plateau_of.resize(n);
  Eigen::Index c = 0;
  kept = 0;
  for (std::size_t k = 0; k < means.rows.size(); ++k) {
    for (std::size_t i = rows[k].first; i < rows[k].second; ++i, ++kept) {
      if (kept % s.decimate != 0) continue;
      for (int a = 0; a < 3; ++a) out.raw(a, c) = log.raw_dps(a)[i];
      out.target.col(c) = means.rows[k].true_dps;
      out.plateau_of[static_cast<std::size_t>(c++)] = k;
    }
  }
  return out;
}

// Each column of x in unit scaling, as MinMaxScaling::to_unit gives it.
Eigen::MatrixXd to_unit_columns(const MinMaxScaling& scaling, const Eigen::MatrixXd& x) {
  Eigen::MatrixXd u(x.rows(), x.cols());
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      const double range = scaling.max[r] - scaling.min[r];
      u(r, i) = range > 0 ? 2.0 * (x(r, i) - scaling.min[r]) / range - 1.0 : 0.0;
    }
  return u;
}

// Min-max scaling from the columns of x in the training subset.
MinMaxScaling training_scaling(const Eigen::MatrixXd& x, const std::vector<int>& subset) {
  MinMaxScaling s;
  s.min = Eigen::VectorXd::Constant(x.rows(), std::numeric_limits<double>::infinity());
  s.max = -s.min;
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    if (subset[static_cast<std::size_t>(i)] != 0) continue;
    s.min = s.min.cwiseMin(x.col(i));
    s.max = s.max.cwiseMax(x.col(i));
  }
  return s;
}

}  // namespace

namespace {

// The rows of each plateau's time span in the blocks of a log (its times increasing), in the
// plateaus' order of time.
class PlateauSpans {
 public:
  explicit PlateauSpans(const PlateauTable& means) : means_(means) {
    for (std::size_t k = 0; k < means.rows.size(); ++k) {
      if (!std::isfinite(means.rows[k].t_start_s))
        throw Error("plateau " + std::to_string(k + 1) + " has no time span");
      order_.push_back(k);
    }
    std::stable_sort(order_.begin(), order_.end(),
                     [&](std::size_t a, std::size_t b) { return means.rows[a].t_start_s < means.rows[b].t_start_s; });
  }
  // visit(plateau, first, last): rows [first, last) of the block lie in that plateau's span.
  template <class Visit>
  void rows_of(const RateLog& block, Visit&& visit) {
    const std::vector<double>& t = block.t_s();
    if (t.empty()) return;
    while (next_ < order_.size() && means_.rows[order_[next_]].t_end_s < t.front()) ++next_;
    for (std::size_t j = next_; j < order_.size() && means_.rows[order_[j]].t_start_s <= t.back(); ++j) {
      const Plateau& p = means_.rows[order_[j]];
      const auto first = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), p.t_start_s) - t.begin());
      const auto last = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), p.t_end_s) - t.begin());
      if (first < last) visit(order_[j], first, last);
    }
  }

 private:
  const PlateauTable& means_;
  std::vector<std::size_t> order_;
  std::size_t next_ = 0;
};

// One plateau's samples, streamed: count, mean and scatter (Welford's update), extremes; deg/s.
struct PlateauMoments {
  std::size_t n = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Vector3d low = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d high = -low;
  void add(const Eigen::Vector3d& x) {
    ++n;
    const Eigen::Vector3d d = x - mean;
    mean += d / static_cast<double>(n);
    scatter.noalias() += d * (x - mean).transpose();
    low = low.cwiseMin(x);
    high = high.cwiseMax(x);
  }
};

Eigen::Vector3d unit_of(const MinMaxScaling& scaling, const Eigen::Vector3d& x) {
  Eigen::Vector3d u;
  for (int r = 0; r < 3; ++r) {
    const double range = scaling.max[r] - scaling.min[r];
    u[r] = range > 0 ? 2.0 * (x[r] - scaling.min[r]) / range - 1.0 : 0.0;
  }
  return u;
}

// The best of the restarts on d, with the fit's counts.
void train_restarts(
    NnFit& fit, TrainingData d, const MinMaxScaling& in, const MinMaxScaling& out, const NnSettings& s) {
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
  fit.model = std::move(best);
}

// The network on raw samples as per-plateau statistics, the log read in blocks: one pass for each
// plateau's moments, in memory that does not grow with the log. The same groups as summarise_groups
// makes of the samples in memory, to rounding.
NnFit fit_nn_streamed(const FitData& data, const NnSettings& s) {
  const PlateauTable& means = data.means;
  std::vector<PlateauMoments> moments(means.rows.size());
  {
    PlateauSpans spans(means);
    data.replay_log([&](const RateLog& b) {
      spans.rows_of(b, [&](std::size_t k, std::size_t first, std::size_t last) {
        for (std::size_t r = first; r < last; ++r)
          moments[k].add(Eigen::Vector3d(b.raw_dps(0)[r], b.raw_dps(1)[r], b.raw_dps(2)[r]));
      });
    });
  }
  Rng rng(s.seed, Stream::nn_division);
  const std::vector<int> by_plateau = divide_units(means.rows.size(), s, rng, means.label());
  MinMaxScaling in, out;
  in.min = Eigen::VectorXd::Constant(3, std::numeric_limits<double>::infinity());
  in.max = -in.min;
  out.min = in.min;
  out.max = in.max;
  for (std::size_t k = 0; k < means.rows.size(); ++k) {
    if (by_plateau[k] != 0 || moments[k].n == 0) continue;
    in.min = in.min.cwiseMin(moments[k].low);
    in.max = in.max.cwiseMax(moments[k].high);
    out.min = out.min.cwiseMin(means.rows[k].true_dps);
    out.max = out.max.cwiseMax(means.rows[k].true_dps);
  }
  std::vector<GroupStatistics> groups;
  NnFit fit;
  std::size_t counts[3] = {0, 0, 0};
  Eigen::Vector3d scale;  // d(unit)/d(deg/s) of each input axis
  for (int r = 0; r < 3; ++r) {
    const double range = in.max[r] - in.min[r];
    scale[r] = range > 0 ? 2.0 / range : 0.0;
  }
  for (std::size_t k = 0; k < means.rows.size(); ++k) {
    const PlateauMoments& m = moments[k];
    if (m.n == 0) continue;
    GroupStatistics g;
    g.total = static_cast<double>(m.n);
    g.mean = unit_of(in, m.mean);
    g.scatter = scale.asDiagonal() * m.scatter * scale.asDiagonal();
    g.target = unit_of(out, means.rows[k].true_dps);
    g.subset = by_plateau[k];
    groups.push_back(std::move(g));
    counts[by_plateau[k]] += m.n;
  }
  if (groups.empty()) throw_at(means.label(), 0, "no samples of the log fall in the plateaus' time spans");
  train_restarts(fit, group_points(groups), in, out, s);
  fit.model->train_count = counts[0];
  fit.model->val_count = counts[1];
  fit.model->test_count = counts[2];
  // The plot's samples: the log read again, block by block.
  fit.replay = [replay = data.replay_log, means, by_plateau](const SampleVisitor& visit) {
    PlateauSpans spans(means);
    Eigen::MatrixXd raw, target;
    std::vector<int> subset;
    std::vector<std::array<std::size_t, 3>> found;  // plateau, first row, last row of one block
    replay([&](const RateLog& b) {
      found.clear();
      std::size_t n = 0;
      spans.rows_of(b, [&](std::size_t k, std::size_t first, std::size_t last) {
        found.push_back({k, first, last});
        n += last - first;
      });
      if (n == 0) return;
      raw.resize(3, static_cast<Eigen::Index>(n));
      target.resize(3, static_cast<Eigen::Index>(n));
      subset.clear();
      Eigen::Index c = 0;
      for (const auto& [k, first, last] : found)
        for (std::size_t r = first; r < last; ++r, ++c) {
          for (int a = 0; a < 3; ++a) raw(a, c) = b.raw_dps(a)[r];
          target.col(c) = means.rows[k].true_dps;
          subset.push_back(by_plateau[k]);
        }
      visit(raw, target, subset);
    });
  };
  return fit;
}

}  // namespace

NnFit fit_nn(const FitData& data, const NnSettings& s) {
  const PlateauTable& means = data.means;
  if (means.rows.empty()) throw Error("no plateaus to train the network on");
  if (!data.log && data.replay_log && s.samples == TrainingSamples::raw && s.raw_loss == RawLoss::statistics &&
      s.divide == Division::plateau && s.decimate == 1)
    return fit_nn_streamed(data, s);
  Samples samples = gather_samples(data, s);
  const auto n = static_cast<std::size_t>(samples.raw.cols());
  Rng rng(s.seed, Stream::nn_division);
  std::vector<int> subset;
  if (s.divide == Division::plateau) {
    const std::vector<int> by_plateau = divide_units(means.rows.size(), s, rng, means.label());
    subset.resize(n);
    for (std::size_t i = 0; i < n; ++i) subset[i] = by_plateau[samples.plateau_of[i]];
  } else {
    subset = divide_units(n, s, rng, means.label());
  }
  // Scaling from the training subset's ranges.
  const MinMaxScaling in = training_scaling(samples.raw, subset), out = training_scaling(samples.target, subset);
  TrainingData d;
  d.inputs = to_unit_columns(in, samples.raw);
  d.targets = to_unit_columns(out, samples.target);
  d.subset = subset;
  if (s.samples == TrainingSamples::raw && s.raw_loss == RawLoss::statistics)
    d = summarise_groups(d, samples.plateau_of);
  NnFit fit;
  fit.raw_dps = std::move(samples.raw);
  fit.true_dps = std::move(samples.target);
  fit.subset = std::move(subset);
  train_restarts(fit, std::move(d), in, out, s);
  fit.model->train_count = static_cast<std::size_t>(std::count(fit.subset.begin(), fit.subset.end(), 0));
  fit.model->val_count = static_cast<std::size_t>(std::count(fit.subset.begin(), fit.subset.end(), 1));
  fit.model->test_count = static_cast<std::size_t>(std::count(fit.subset.begin(), fit.subset.end(), 2));
  return fit;
}

void for_each_sample_block(const NnFit& fit, const SampleVisitor& visit) {
  if (fit.raw_dps.cols() == 0 && fit.replay) return fit.replay(visit);
  visit(fit.raw_dps, fit.true_dps, fit.subset);
}

ModelType nn_model_type() {
  return {NnModel::kType,
          "the paper's back-propagation network: 3 inputs, tanh hidden layer(s) (--hidden 5), 3 linear outputs",
          [](const FitData& data, const Json& settings) -> std::unique_ptr<Model> {
            return std::move(fit_nn(data, NnSettings::from_json(settings)).model);
          },
          &NnModel::read};
}

}  // namespace gyrocal
