#include "gyrocal/evaluate/compare.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <mutex>
#include <optional>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/evaluate/metrics.hpp"
#include "gyrocal/evaluate/validate.hpp"
#include "gyrocal/models/model.hpp"

namespace gyrocal {

namespace {

std::string display_name(const CompareModel& m) {
  if (!m.label.empty()) return m.label;
  if (m.settings.is_null() || m.settings.empty()) return m.type;
  std::string s = m.type + "(";
  bool first = true;
  for (const auto& [key, value] : m.settings.items()) {
    s += (first ? "" : ",") + key + "=" + (value.is_string() ? value.get<std::string>() : value.dump());
    first = false;
  }
  return s + ")";
}

}  // namespace

BandSummary bootstrap_mean(const std::vector<double>& values,
                           const std::vector<std::size_t>& group,
                           std::size_t resamples,
                           double confidence,
                           std::uint64_t seed) {
  BandSummary b;
  b.count = values.size();
  if (values.empty()) return b;
  if (group.size() != values.size()) throw Error("bootstrap_mean: one group index per value");
  double sum = 0;
  for (double v : values) sum += v;
  b.mean_dps = sum / static_cast<double>(values.size());
  // Per group: sum and count; a resample draws groups with replacement.
  std::vector<std::size_t> ids = group;
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::vector<double> gsum(ids.size(), 0.0), gcount(ids.size(), 0.0);
  for (std::size_t k = 0; k < values.size(); ++k) {
    const std::size_t g = static_cast<std::size_t>(std::lower_bound(ids.begin(), ids.end(), group[k]) - ids.begin());
    gsum[g] += values[k];
    gcount[g] += 1;
  }
  if (resamples == 0 || ids.size() < 2) {
    b.ci_low_dps = b.ci_high_dps = b.mean_dps;
    return b;
  }
  Rng rng(seed, Stream::bootstrap);
  std::vector<double> means(resamples);
  for (double& m : means) {
    double s = 0, c = 0;
    for (std::size_t draw = 0; draw < ids.size(); ++draw) {
      const std::size_t g = static_cast<std::size_t>(rng.uniform() * static_cast<double>(ids.size()));
      s += gsum[g];
      c += gcount[g];
    }
    m = s / c;
  }
  std::sort(means.begin(), means.end());
  const double tail = 0.5 * (1.0 - confidence);
  b.ci_low_dps = quantile_sorted(means, tail);
  b.ci_high_dps = quantile_sorted(means, 1.0 - tail);
  return b;
}

std::vector<CompareModel> comparison_models(const std::vector<std::string>& types,
                                            int poly_degree,
                                            int nn_restarts,
                                            std::uint64_t seed) {
  std::vector<std::string> names = types;
  if (names.empty())
    for (const ModelType& t : model_types()) names.push_back(t.name);
  std::vector<CompareModel> models;
  for (const std::string& name : names) {
    find_model_type(name);
    Json settings = Json::object();
    if (name == "poly") settings["degree"] = poly_degree;
    if (name == "nn") settings["restarts"] = nn_restarts, settings["seed"] = seed;
    models.push_back({name, settings, name});
  }
  return models;
}

void CompareOptions::validate() const {
  if (!(confidence > 0 && confidence < 1)) throw_usage(fmt::format("confidence {} is not between 0 and 1", confidence));
  if (!(low_band_dps > 0) || !std::isfinite(low_band_dps))
    throw_usage(fmt::format("the low band's limit must be a finite number > 0 deg/s, not {:g}", low_band_dps));
  if (bootstrap_resamples > 1000000) throw_usage("--bootstrap: at most 1000000 resamples");
  for (const CompareModel& m : models) find_model_type(m.type);
  for (double v : sensed_from_dps)
    if (!(v >= 0) || !std::isfinite(v))
      throw_usage(fmt::format("the sensed rates must start at a finite rate >= 0 deg/s, not {:g}", v));
}

namespace {

// One fit of one model: without the plateaus of one held-out rate magnitude (a fold), or on all
// means (the model scored on the validation table).
struct FoldResult {
  std::vector<HeldOutError> errors;  // on the held-out plateaus
  std::string failure;               // why the model could not be fitted, when it could not
  std::unique_ptr<Model> full;       // the fit on all means
};

// held_out_dps: the magnitude to hold out, or nullopt for the fit on all means. A usage error
// (bad settings) is the user's and propagates; any other is the fold's failure.
FoldResult run_fold(const ModelType& type,
                    const Json& settings,
                    const PlateauTable& means,
                    std::optional<double> held_out_dps) {
  FoldResult result;
  FitData data;
  data.means.source = means.source;
  std::vector<const Plateau*> held;
  for (const Plateau& p : means.rows) {
    if (held_out_dps && std::abs(p.rate_dps) == *held_out_dps)
      held.push_back(&p);
    else
      data.means.rows.push_back(p);
  }
  try {
    std::unique_ptr<Model> model = type.fit(data, settings);
    for (const Plateau* p : held) {
      const Eigen::Vector3d w = model->rate_dps(p->raw_dps);
      result.errors.push_back({p->axis, p->rate_dps, std::abs(w[p->axis] - p->true_dps[p->axis]),
                               static_cast<std::size_t>(p - means.rows.data())});
    }
    if (!held_out_dps) result.full = std::move(model);
  } catch (const Error& e) {
    if (e.kind() == ErrorKind::usage) throw;
    result.failure = held_out_dps ? fmt::format("without {:g} deg/s: {}", *held_out_dps, e.what())
                                  : fmt::format("on all means: {}", e.what());
  }
  return result;
}

// Errors split into the low band (|rate| <= low_band_dps) and the high band, each with the group
// (fold or plateau) it belongs to, for the bootstrap.
// Rates below the sensed limit of their axis are left out.
struct Bands {
  std::vector<double> low, high;
  std::vector<std::size_t> low_group, high_group;
  void add(const HeldOutError& e, std::size_t group, const CompareOptions& o) {
    if (std::abs(e.rate_dps) < o.sensed_from_dps[static_cast<std::size_t>(e.axis)]) return;
    const bool is_low = std::abs(e.rate_dps) <= o.low_band_dps;
    (is_low ? low : high).push_back(e.abs_error_dps);
    (is_low ? low_group : high_group).push_back(group);
  }
};

// The bands, their intervals and the ranks of every model of c, from its errors, as options say.
void score(Comparison& c, const CompareOptions& options) {
  c.low_band_dps = options.low_band_dps;
  c.confidence = options.confidence;
  c.sensed_from_dps = options.sensed_from_dps;
  c.bootstrap_resamples = options.bootstrap_resamples;
  c.seed = options.seed;
  const std::size_t R = options.bootstrap_resamples;
  for (ModelComparison& m : c.models) {
    Bands cv;
    for (const HeldOutError& e : m.held_out) {
      // The fold: the held-out magnitude's place in the list.
      const auto fold = std::lower_bound(c.held_out_dps.begin(), c.held_out_dps.end(), std::abs(e.rate_dps));
      cv.add(e, static_cast<std::size_t>(fold - c.held_out_dps.begin()), options);
    }
    m.low = bootstrap_mean(cv.low, cv.low_group, R, options.confidence, options.seed);
    m.high = bootstrap_mean(cv.high, cv.high_group, R, options.confidence, options.seed + 1);
    if (c.has_validation) {
      Bands v;
      for (const HeldOutError& e : m.validated) v.add(e, e.plateau, options);
      m.validation_low = bootstrap_mean(v.low, v.low_group, R, options.confidence, options.seed + 2);
      m.validation_high = bootstrap_mean(v.high, v.high_group, R, options.confidence, options.seed + 3);
    }
  }
  // Ranks per band among the models fitted in every fold with errors in that band; the list in
  // the order of the high band's rank, then the low band's, then as given.
  auto rank = [&](BandSummary ModelComparison::*band, int ModelComparison::*out) {
    std::vector<ModelComparison*> ranked;
    for (ModelComparison& m : c.models) {
      m.*out = 0;
      if (m.failures.empty() && (m.*band).count > 0 && std::isfinite((m.*band).mean_dps)) ranked.push_back(&m);
    }
    std::stable_sort(ranked.begin(), ranked.end(), [&](const ModelComparison* a, const ModelComparison* b) {
      return (a->*band).mean_dps < (b->*band).mean_dps;
    });
    for (std::size_t k = 0; k < ranked.size(); ++k) ranked[k]->*out = static_cast<int>(k + 1);
  };
  rank(&ModelComparison::low, &ModelComparison::low_rank);
  rank(&ModelComparison::high, &ModelComparison::high_rank);
  auto key = [](int r) { return r == 0 ? std::numeric_limits<int>::max() : r; };
  std::stable_sort(c.models.begin(), c.models.end(), [&](const ModelComparison& a, const ModelComparison& b) {
    if (key(a.high_rank) != key(b.high_rank)) return key(a.high_rank) < key(b.high_rank);
    return key(a.low_rank) < key(b.low_rank);
  });
}

}  // namespace

Comparison compare_models(const PlateauTable& means, const CompareOptions& options) {
  options.validate();
  std::vector<CompareModel> models = options.models;
  if (models.empty())
    for (const ModelType& t : model_types()) models.push_back({t.name, Json::object(), ""});
  std::vector<const ModelType*> types;
  std::vector<std::string> names;
  for (const CompareModel& m : models) {
    types.push_back(&find_model_type(m.type));
    names.push_back(display_name(m));
    if (std::count(names.begin(), names.end(), names.back()) > 1)
      throw_usage("compare: the model " + names.back() + " is listed twice");
  }

  Comparison out;
  out.low_band_dps = options.low_band_dps;
  out.confidence = options.confidence;
  out.has_validation = options.validation != nullptr;
  for (const Plateau& p : means.rows)
    if (p.rate_dps != 0) out.held_out_dps.push_back(std::abs(p.rate_dps));
  std::sort(out.held_out_dps.begin(), out.held_out_dps.end());
  out.held_out_dps.erase(std::unique(out.held_out_dps.begin(), out.held_out_dps.end()), out.held_out_dps.end());
  if (out.held_out_dps.size() < 2)
    throw_at(means.source, 0, "cross-validation needs plateaus at two or more nonzero rate magnitudes");

  // One job per model and fold, and one per model fitted on all means (fold index F), all in
  // parallel; each writes only its own result.
  const std::size_t F = out.held_out_dps.size(), M = models.size();
  std::vector<FoldResult> jobs(M * (F + 1));
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  parallel_for(jobs.size(), options.threads, [&](std::size_t j) {
    const std::size_t m = j / (F + 1), fold = j % (F + 1);
    jobs[j] = run_fold(*types[m], models[m].settings, means,
                       fold < F ? std::optional<double>(out.held_out_dps[fold]) : std::nullopt);
    const std::size_t finished = ++done;
    if (options.progress) {
      std::lock_guard lock(progress_mutex);
      options.progress(static_cast<double>(finished) / static_cast<double>(jobs.size()));
    }
  });

  // Per model, in index order: its errors, then the bands and ranks.
  for (std::size_t m = 0; m < M; ++m) {
    ModelComparison c;
    c.model = names[m];
    for (std::size_t fold = 0; fold <= F; ++fold) {
      const FoldResult& job = jobs[m * (F + 1) + fold];
      if (!job.failure.empty()) c.failures.push_back(job.failure);
      if (fold == F) {
        if (job.full) c.parameters = job.full->parameter_count();
        continue;
      }
      c.held_out.insert(c.held_out.end(), job.errors.begin(), job.errors.end());
    }
    const std::unique_ptr<Model>& full = jobs[m * (F + 1) + F].full;
    if (options.validation && full)
      for (const ValidationRow& r : validate(*options.validation, {NamedModel{c.model, full.get()}}))
        c.validated.push_back({r.axis, r.rate_dps, r.abs_error_dps, r.plateau});
    out.models.push_back(std::move(c));
  }
  score(out, options);
  // A ranking needs at least one model scored: when every model failed somewhere, it is a failed
  // computation, with the reasons.
  if (std::none_of(out.models.begin(), out.models.end(), [](const ModelComparison& m) { return m.failures.empty(); })) {
    std::string reasons;
    for (const ModelComparison& m : out.models)
      if (!m.failures.empty()) reasons += "; " + m.model + ": " + m.failures.front();
    throw_at(means.label(), 0, "no model could be fitted in every fold, so there is no ranking" + reasons);
  }
  return out;
}

std::array<double, 3> sensed_from_metrics(const PlateauTable& means) {
  const Metrics m = compute_metrics(means);
  std::array<double, 3> out = {0, 0, 0};
  for (std::size_t i = 0; i < 3; ++i)
    if (std::isfinite(m.axes[i].threshold_dps)) out[i] = m.axes[i].threshold_dps;
  return out;
}

Comparison rescore(const Comparison& comparison, const CompareOptions& options) {
  options.validate();
  Comparison out = comparison;
  score(out, options);
  return out;
}

Json comparison_to_json(const Comparison& c) {
  Json out = Json::array();
  auto number = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  for (const ModelComparison& m : c.models)
    for (const HeldOutError& e : m.held_out)
      out.push_back({{"model", m.model},
                     {"axis", axis_name(e.axis)},
                     {"rate_dps", e.rate_dps},
                     {"abs_error_dps", e.abs_error_dps}});
  auto rank = [](int r) { return r > 0 ? Json(r) : Json(nullptr); };
  for (const ModelComparison& m : c.models) {
    Json s = {{"model", m.model},
              {"summary", true},
              {"low_band_rank", rank(m.low_rank)},
              {"high_band_rank", rank(m.high_rank)},
              {"parameters", m.parameters},
              {"low_band_limit_dps", c.low_band_dps},
              {"confidence", c.confidence},
              {"low_band_dps", number(m.low.mean_dps)},
              {"low_band_ci_dps", {number(m.low.ci_low_dps), number(m.low.ci_high_dps)}},
              {"low_band_count", m.low.count},
              {"high_band_dps", number(m.high.mean_dps)},
              {"high_band_ci_dps", {number(m.high.ci_low_dps), number(m.high.ci_high_dps)}},
              {"high_band_count", m.high.count},
              {"failures", m.failures}};
    if (c.sensed_from_dps != std::array<double, 3>{0, 0, 0})
      s["sensed_from_dps"] = {c.sensed_from_dps[0], c.sensed_from_dps[1], c.sensed_from_dps[2]};
    if (c.has_validation) {
      s["validation_low_band_dps"] = number(m.validation_low.mean_dps);
      s["validation_high_band_dps"] = number(m.validation_high.mean_dps);
    }
    out.push_back(s);
  }
  return out;
}

std::string comparison_table(const Comparison& c, bool per_rate) {
  auto band = [](const BandSummary& b) {
    if (b.count == 0) return fmt::format("{:>26}", "-");
    return fmt::format("{:>9.4f} [{:.4f}, {:.4f}]", b.mean_dps, b.ci_low_dps, b.ci_high_dps);
  };
  std::string s = fmt::format(
      "Leave-one-rate-out cross-validation: {} rate magnitudes held out in turn ({:g} to {:g} deg/s), each model\n"
      "refitted without them. Mean absolute error on the rotated axis (deg/s) with {:g} % bootstrap intervals;\n"
      "low band |rate| <= {:g} deg/s, high band above. Ranked in each band by its mean (rank low, high),\n"
      "listed by the high band.\n",
      c.held_out_dps.size(), c.held_out_dps.front(), c.held_out_dps.back(), 100 * c.confidence, c.low_band_dps);
  if (c.sensed_from_dps != std::array<double, 3>{0, 0, 0})
    s += fmt::format(
        "Sensed rates only: the plateaus below the threshold of their axis (x {:g}, y {:g}, z {:g} deg/s) are left "
        "out.\n",
        c.sensed_from_dps[0], c.sensed_from_dps[1], c.sensed_from_dps[2]);
  s += fmt::format("  {:>4} {:>4} {:<16} {:>10} {:>26} {:>26}", "low", "high", "model", "parameters",
                   "cv low band (deg/s)", "cv high band (deg/s)");
  if (c.has_validation) s += fmt::format(" {:>14} {:>14}", "val low (deg/s)", "val high (deg/s)");
  s += "\n";
  auto rank = [](int r) { return r > 0 ? fmt::format("{:>4}", r) : fmt::format("{:>4}", "-"); };
  for (const ModelComparison& m : c.models) {
    s += fmt::format("  {} {} {:<16} {:>10} {} {}", rank(m.low_rank), rank(m.high_rank), m.model, m.parameters,
                     band(m.low), band(m.high));
    if (c.has_validation) {
      auto v = [](const BandSummary& b) {
        return b.count ? fmt::format("{:>15.4f}", b.mean_dps) : fmt::format("{:>15}", "-");
      };
      s += fmt::format(" {}  {}", v(m.validation_low), v(m.validation_high));
    }
    s += "\n";
    for (const std::string& f : m.failures) s += "       " + m.model + " could not be fitted " + f + "\n";
  }
  if (!per_rate) return s;
  // Where each model wins: the mean error at each held-out magnitude (both signs, all frames).
  s += "\nMean absolute error at each held-out rate magnitude (deg/s), fitted without it\n";
  s += fmt::format("  {:>9}", "|rate|");
  for (const ModelComparison& m : c.models) s += fmt::format(" {:>14}", m.model.substr(0, 14));
  s += "\n";
  for (double rate : c.held_out_dps) {
    s += fmt::format("  {:>9g}", rate);
    for (const ModelComparison& m : c.models) {
      double sum = 0;
      std::size_t n = 0;
      for (const HeldOutError& e : m.held_out)
        if (std::abs(e.rate_dps) == rate) {
          sum += e.abs_error_dps;
          ++n;
        }
      s += n ? fmt::format(" {:>14.4f}", sum / static_cast<double>(n)) : fmt::format(" {:>14}", "-");
    }
    s += "\n";
  }
  return s;
}

}  // namespace gyrocal
