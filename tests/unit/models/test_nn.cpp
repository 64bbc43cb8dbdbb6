#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include "gyrocal/core/json.hpp"
#include "gyrocal/core/random.hpp"
#include "gyrocal/models/linear.hpp"
#include "gyrocal/models/network.hpp"
#include "gyrocal/models/nn.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Network, JacobianMatchesFiniteDifferences) {
  for (const std::vector<int>& sizes :
       {std::vector<int>{3, 5, 3}, std::vector<int>{3, 4, 6, 3}, std::vector<int>{2, 1}}) {
    Network net(sizes);
    net.initialise(11);
    Rng rng(5, Stream::user);
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd x(sizes.front());
      for (auto& v : x) v = 2 * rng.uniform() - 1;
      Eigen::VectorXd y;
      Eigen::MatrixXd J;
      net.jacobian(x, y, J);
      EXPECT_LT((y - net.forward(x)).norm(), 1e-14);
      const Eigen::VectorXd theta = net.parameters();
      for (Eigen::Index p = 0; p < theta.size(); ++p) {
        // Central differences: error O(h^2) ~ 1e-10 for h = 1e-5.
        const double h = 1e-5;
        Eigen::VectorXd plus = theta, minus = theta;
        plus[p] += h;
        minus[p] -= h;
        net.set_parameters(plus);
        const Eigen::VectorXd yp = net.forward(x);
        net.set_parameters(minus);
        const Eigen::VectorXd ym = net.forward(x);
        net.set_parameters(theta);
        const Eigen::VectorXd fd = (yp - ym) / (2 * h);
        EXPECT_LT((fd - J.col(p)).cwiseAbs().maxCoeff(), 1e-8) << "parameter " << p;
      }
    }
  }
}

TEST(Network, NormalEquationsAgreeWithTheExplicitJacobian) {
  for (const std::vector<int>& sizes : {std::vector<int>{3, 5, 3}, std::vector<int>{3, 4, 2, 3}}) {
    Network net(sizes);
    net.initialise(3);
    TrainingData d;
    const int n = 5000;  // more than one accumulation chunk
    Rng rng(8, Stream::user);
    d.inputs.resize(3, n);
    d.targets.resize(3, n);
    for (int i = 0; i < n; ++i) {
      for (int r = 0; r < 3; ++r) d.inputs(r, i) = 2 * rng.uniform() - 1, d.targets(r, i) = 2 * rng.uniform() - 1;
      d.subset.push_back(i % 3);
    }
    const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());
    Eigen::MatrixXd JtJ;
    Eigen::VectorXd Jte;
    double sse = 0, weight = 0;
    // The sums from the explicit Jacobian, each sample counted by its weight (1 without weights),
    // against normal_equations both ways.
    auto check = [&] {
      JtJ = Eigen::MatrixXd::Zero(P, P);
      Jte = Eigen::VectorXd::Zero(P);
      sse = 0;
      weight = 0;
      for (int i = 0; i < n; ++i) {
        if (d.subset[static_cast<std::size_t>(i)] != 0) continue;
        Eigen::VectorXd y;
        Eigen::MatrixXd J;
        net.jacobian(d.inputs.col(i), y, J);
        const Eigen::VectorXd e = y - d.targets.col(i);
        const double w = d.weight.empty() ? 1.0 : d.weight[static_cast<std::size_t>(i)];
        JtJ += w * J.transpose() * J;
        Jte += w * J.transpose() * e;
        sse += w * e.squaredNorm();
        weight += w;
      }
      for (bool structured : {true, false}) {
        const NormalEquations ne = normal_equations(net, d, 0, structured);
        EXPECT_LT((ne.JtJ - JtJ).cwiseAbs().maxCoeff(), 1e-9 * JtJ.cwiseAbs().maxCoeff()) << structured;
        EXPECT_LT((ne.Jte - Jte).cwiseAbs().maxCoeff(), 1e-9 * Jte.cwiseAbs().maxCoeff()) << structured;
        EXPECT_NEAR(ne.sse, sse, 1e-9 * sse);
      }
    };
    check();
    // Weighted samples count as that many.
    d.weight.resize(static_cast<std::size_t>(n));
    for (double& w : d.weight) w = 0.1 + 3 * rng.uniform();
    check();
    EXPECT_NEAR(subset_mse(net, d, 0), sse / (weight * 3), 1e-9 * sse / weight);
  }
}

// Samples of an odd cubic on the x axis: raw = 1.2 w + 0.0004 w^3, w from -40 to 40 deg/s.
PlateauTable cubic_means(int points) {
  PlateauTable t;
  t.source = "cubic";
  for (int k = 0; k < points; ++k) {
    const double w = -40.0 + 80.0 * k / (points - 1);
    Plateau p;
    p.rate_dps = w;
    p.true_dps = {w, 0, 0};
    p.raw_dps = {1.2 * w + 0.0004 * w * w * w, 0.01, -0.02};
    p.n = 1000;
    t.rows.push_back(p);
  }
  return t;
}

TEST(Network, LearnsASmoothNonlinearMap) {
  NnSettings s;
  s.restarts = 3;
  const NnFit fit = fit_nn(FitData{cubic_means(81), nullptr, {}}, s);
  // Checked between the training points, where the network never saw a sample. A straight line
  // misses this curve by up to 3 deg/s; the network must be within 0.05 deg/s (0.06 % of the range).
  double worst = 0;
  for (int k = 0; k < 400; ++k) {
    const double w = -39.0 + 78.0 * (k + 0.5) / 400;
    const Eigen::Vector3d raw(1.2 * w + 0.0004 * w * w * w, 0.01, -0.02);
    worst = std::max(worst, std::abs(fit.model->rate_dps(raw)[0] - w));
  }
  EXPECT_LT(worst, 0.05);
}

TEST(Network, LevenbergMarquardtNeverRaisesTheTrainingError) {
  const NnFit fit = fit_nn(FitData{cubic_means(41), nullptr, {}}, NnSettings{});
  const auto& epochs = fit.model->training.epochs;
  ASSERT_GT(epochs.size(), 3u);
  for (std::size_t k = 1; k < epochs.size(); ++k) EXPECT_LE(epochs[k].train_mse, epochs[k - 1].train_mse) << k;
}

TEST(Network, EarlyStoppingReturnsTheBestValidationEpoch) {
  // Noisy targets: the network overfits, the validation error turns up, training stops.
  PlateauTable t = cubic_means(60);
  Rng rng(9, Stream::user);
  for (Plateau& p : t.rows) p.raw_dps[0] += 0.8 * rng.normal();
  NnSettings s;
  s.hidden = {12};
  const NnFit fit = fit_nn(FitData{t, nullptr, {}}, s);
  const TrainSummary& tr = fit.model->training;
  EXPECT_EQ(tr.stop_reason, StopReason::validation);
  EXPECT_EQ(tr.stop_text(), "validation error did not improve for 6 epochs");
  EXPECT_EQ(tr.epochs.back().epoch, tr.best_epoch + 6);
  double best = 1e300;
  for (const EpochRecord& e : tr.epochs) best = std::min(best, e.val_mse);
  EXPECT_EQ(tr.epochs[static_cast<std::size_t>(tr.best_epoch)].val_mse, best);
  EXPECT_EQ(tr.best_val_mse, best);
  // The returned weights are those of the best epoch: their validation error is that epoch's.
  EXPECT_EQ(subset_mse(fit.model->network(), fit.scaled, 1), best);
  EXPECT_GT(subset_mse(fit.model->network(), fit.scaled, 1), 0.0);
}

// A short simulated rate-table run, segmented, and the settings of a raw fit divided by plateau.
struct RawRun {
  RatePlan plan;
  RateLog log;
  SegmentResult seg;
  NnSettings settings;
};
RawRun raw_run() {
  RawRun r;
  SeriesPlanOptions po;
  po.timing.hold_s = 6;
  r.plan = make_series_plan(po);
  r.log = simulate(r.plan, load_device("paper"));
  r.seg = segment(r.log, &r.plan);
  r.settings.samples = TrainingSamples::raw;
  r.settings.divide = Division::plateau;
  return r;
}

// The network on raw samples as per-plateau statistics, the log streamed in blocks (read once for
// the statistics, again for the plot's samples), against the same fit with the log in memory: the
// same groups to rounding, so the same network to far below the noise, the same counts, and the
// same samples replayed.
TEST(Network, RawStatisticsFromAStreamedLogMatchTheLogInMemory) {
  const RawRun run = raw_run();
  const RateLog& log = run.log;
  const SegmentResult& seg = run.seg;
  NnSettings s = run.settings;
  s.train.max_epochs = 40;
  const NnFit memory = fit_nn(FitData{seg.table, &log, {}}, s);
  int passes = 0;
  const LogReplay replay = [&](const std::function<void(const RateLog&)>& visit) {
    ++passes;
    RateLog shell = log;
    for (auto& c : shell.columns) c.clear();
    for (std::size_t first = 0; first < log.rows(); first += 997) {  // blocks that cut the plateaus
      RateLog block = shell;
      const std::size_t last = std::min(log.rows(), first + 997);
      for (std::size_t j = 0; j < log.columns.size(); ++j)
        block.columns[j].assign(log.columns[j].begin() + static_cast<std::ptrdiff_t>(first),
                                log.columns[j].begin() + static_cast<std::ptrdiff_t>(last));
      visit(block);
    }
  };
  const NnFit streamed = fit_nn(FitData{seg.table, nullptr, replay}, s);
  EXPECT_EQ(passes, 1);
  EXPECT_EQ(streamed.raw_dps.cols(), 0);  // nothing held
  ASSERT_EQ(streamed.scaled.inputs.cols(), memory.scaled.inputs.cols());
  EXPECT_LT((streamed.scaled.inputs - memory.scaled.inputs).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(streamed.scaled.subset, memory.scaled.subset);
  EXPECT_EQ(streamed.model->train_count, memory.model->train_count);
  EXPECT_EQ(streamed.model->val_count, memory.model->val_count);
  EXPECT_EQ(streamed.model->test_count, memory.model->test_count);
  EXPECT_EQ(streamed.model->training.epochs.size(), memory.model->training.epochs.size());
  EXPECT_LT((streamed.model->network().parameters() - memory.model->network().parameters()).cwiseAbs().maxCoeff(),
            1e-6);
  // The plot's samples: every one, in the log's order, with its target and subset.
  Eigen::Index n = 0;
  bool same = true;
  for_each_sample_block(streamed,
                        [&](const Eigen::MatrixXd& raw, const Eigen::MatrixXd& target, const std::vector<int>& subset) {
                          for (Eigen::Index i = 0; i < raw.cols(); ++i, ++n)
                            same = same && n < memory.raw_dps.cols() && raw.col(i) == memory.raw_dps.col(n) &&
                                   target.col(i) == memory.true_dps.col(n) &&
                                   subset[static_cast<std::size_t>(i)] == memory.subset[static_cast<std::size_t>(n)];
                        });
  EXPECT_EQ(passes, 2);
  EXPECT_EQ(n, memory.raw_dps.cols());
  EXPECT_TRUE(same);
}

TEST(Network, SameSeedSameWeightsWhateverTheThreads) {
  const RawRun run = raw_run();
  const RateLog& log = run.log;
  const SegmentResult& seg = run.seg;
  NnSettings s = run.settings;
  s.train.max_epochs = 15;
  s.train.threads = 1;
  const NnFit a = fit_nn(FitData{seg.table, &log, {}}, s);
  s.train.threads = 2;
  const NnFit b = fit_nn(FitData{seg.table, &log, {}}, s);
  EXPECT_GT(a.raw_dps.cols(), 10000);  // several accumulation chunks
  EXPECT_EQ(a.model->network().parameters(), b.model->network().parameters());
  s.seed = 2;
  const NnFit c = fit_nn(FitData{seg.table, &log, {}}, s);
  EXPECT_NE(a.model->network().parameters(), c.model->network().parameters());
  // Whole plateaus are held out: all samples of one true rate vector share one subset.
  std::map<std::tuple<double, double, double>, std::set<int>> subsets;
  for (Eigen::Index i = 0; i < a.true_dps.cols(); ++i)
    subsets[{a.true_dps(0, i), a.true_dps(1, i), a.true_dps(2, i)}].insert(a.subset[static_cast<std::size_t>(i)]);
  for (const auto& [rate, in] : subsets)
    if (std::get<0>(rate) != 0 || std::get<1>(rate) != 0 || std::get<2>(rate) != 0) {
      EXPECT_EQ(in.size(), 1u);
    }
  EXPECT_GT(a.model->train_count, 0u);
  EXPECT_GT(a.model->val_count, 0u);
}

TEST(Network, ModelFileReadsBackExactly) {
  NnSettings s;
  s.restarts = 2;
  const NnFit fit = fit_nn(FitData{cubic_means(31), nullptr, {}}, s);
  const auto dir = test::temp_dir("nnmodel");
  const std::string path = (dir / "nn.json").string();
  save_model(path, *fit.model);
  const auto back = load_model(path);
  ASSERT_EQ(back->type(), "nn");
  EXPECT_EQ(back->to_json(), fit.model->to_json());
  const Eigen::Vector3d raw(12.3, 0.01, -0.02);
  EXPECT_EQ(back->rate_dps(raw), fit.model->rate_dps(raw));
  // The batch path agrees with the single-sample path.
  std::vector<double> x = {12.3, -40, 0}, y = {0.01, 0.01, 0.01}, z = {-0.02, -0.02, -0.02}, ox(3), oy(3), oz(3);
  const double* in[3] = {x.data(), y.data(), z.data()};
  double* out[3] = {ox.data(), oy.data(), oz.data()};
  back->rate_dps_batch(in, out, 3);
  for (std::size_t r = 0; r < 3; ++r) EXPECT_NEAR(ox[r], back->rate_dps({x[r], y[r], z[r]})[0], 1e-12);
  // A file with a layer of the wrong shape is refused with its path.
  Json bad = fit.model->to_json();
  bad["layers"][0]["weights"].erase(0);
  test::expect_error([&] { model_from_json(bad, "nn.json"); }, {"nn.json", "layers[0].weights", "5 rows of 3"});
}

TEST(Network, BadSettingsAreRefusedClearly) {
  const FitData data{cubic_means(69), nullptr, {}};
  test::expect_error(
      [&] {
        fit_nn(data, NnSettings::from_json({{"hidden", {0}}}));
      },
      {"1 to 1000 units"}, ErrorKind::usage);
  test::expect_error(
      [&] {
        fit_nn(data, NnSettings::from_json({{"val_ratio", 0.001}, {"train_ratio", 0.849}}));
      },
      {"validation subset is empty"}, ErrorKind::usage);
  test::expect_error(
      [&] {
        NnSettings::from_json({{"colour", "blue"}});
      },
      {"unknown setting 'colour'"}, ErrorKind::usage);
  test::expect_error([&] { NnSettings::from_json({{"trainer", "adam"}}); }, {"lm, gd or gdx"}, ErrorKind::usage);
  test::expect_error([&] { NnSettings::from_json({{"train_ratio", 0.5}}); }, {"add up to 1"}, ErrorKind::usage);
  test::expect_error(
      [&] {
        fit_nn(data, NnSettings::from_json({{"samples", "raw"}}));
      },
      {"needs the log"}, ErrorKind::usage);
  test::expect_error(
      [&] {
        fit_nn(FitData{cubic_means(2), nullptr, {}}, NnSettings{});
      },
      {"cubic", "subset is empty", "too few plateaus"}, ErrorKind::data);
}

TEST(Network, GradientDescentTrainersLowerTheError) {
  for (const char* trainer : {"gd", "gdx"}) {
    NnSettings s = NnSettings::from_json({{"trainer", trainer}, {"epochs", 300}, {"max_fail", 1000}});
    const NnFit fit = fit_nn(FitData{cubic_means(41), nullptr, {}}, s);
    const auto& e = fit.model->training.epochs;
    EXPECT_LT(e[static_cast<std::size_t>(fit.model->training.best_epoch)].train_mse, 0.5 * e.front().train_mse)
        << trainer;
  }
}

}  // namespace
}  // namespace gyrocal
