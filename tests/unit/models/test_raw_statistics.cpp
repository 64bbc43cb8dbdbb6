// Raw-sample training on per-plateau statistics against the exact per-sample sums, on the noise
// of a real MPU-6050 (tests/data/mpu6050-hand, a 449 s static recording at 100 Hz).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <map>

#include "gyrocal/core/random.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/models/network.hpp"
#include "gyrocal/models/nn.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

// Plateaus of 1000 real samples each: the recording's own bias and noise around a true rate
// vector. Samples are divided at random within each plateau (70/15/15), in unit scaling.
struct Plateaus {
  TrainingData samples;
  std::vector<std::size_t> plateau;
};

Plateaus real_noise_plateaus() {
  const RateLog log = read_log(test::source_dir() + "/tests/data/mpu6050-hand/static_tinit_449s.csv");
  constexpr std::size_t kPer = 1000;
  const std::size_t plateaus = log.rows() / kPer;  // 44
  const double rates_dps[] = {-300, -150, -60, -20, -5, -1, 1, 5, 20, 60, 150, 300, 0, 0};
  constexpr std::size_t kRates = std::size(rates_dps);
  Plateaus p;
  const Eigen::Index n = static_cast<Eigen::Index>(plateaus * kPer);
  Eigen::MatrixXd raw(3, n), truth(3, n);
  Rng rng(5, Stream::user);
  for (std::size_t k = 0; k < plateaus; ++k) {
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    w[static_cast<Eigen::Index>(k % 3)] = rates_dps[k % kRates];
    for (std::size_t s = 0; s < kPer; ++s) {
      const std::size_t i = k * kPer + s;
      const Eigen::Index c = static_cast<Eigen::Index>(i);
      for (int a = 0; a < 3; ++a) raw(a, c) = log.raw_dps(a)[i] + w[a];
      truth.col(c) = w;
      const double u = rng.uniform();
      p.samples.subset.push_back(u < 0.70 ? 0 : (u < 0.85 ? 1 : 2));
      p.plateau.push_back(k);
    }
  }
  const MinMaxScaling in = MinMaxScaling::fit(raw), out = MinMaxScaling::fit(truth);
  p.samples.inputs.resize(3, n);
  p.samples.targets.resize(3, n);
  for (Eigen::Index c = 0; c < n; ++c) {
    p.samples.inputs.col(c) = in.to_unit(raw.col(c));
    p.samples.targets.col(c) = out.to_unit(truth.col(c));
  }
  return p;
}

// Upper bounds on |d^k tanh / dz^k|, k = 0..4: 1, 1, 4 / (3 sqrt 3), 2, and the maximum of
// |8 t (1 - t^2) (2 - 3 t^2)| over t = tanh z in (-1, 1), 4.0859 (rounded up).
constexpr double kTanhDerivative[5] = {1.0, 1.0, 0.7699, 2.0, 4.086};

// The bound of summarise_groups (network.hpp) for a 3-H-3 network: for each group, M3 / 6 times
// (sum |x - m|^3 over the samples and the weighted points), with M3 bounding the third directional
// derivative, within the group's spread, of the squared error (the SSE) and of e^T dy/dtheta_j (J^T e).
struct Bound {
  double sse = 0;
  Eigen::VectorXd jte;
};

Bound third_order_bound(const Network& net, const Plateaus& p, const TrainingData& points, int subset) {
  const int H = net.sizes()[1];
  const Eigen::VectorXd& th = net.parameters();
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> W1(th.data(), H, 3);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> W2(th.data() + 4 * H,
                                                                                                    3, H);
  const double omega = W1.operatorNorm(), w2 = W2.operatorNorm();
  const double* c = kTanhDerivative;
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());
  Bound b;
  b.jte = Eigen::VectorXd::Zero(P);
  // Groups in summarise_groups' order (of their first sample), 6 points each.
  const TrainingData& d = p.samples;
  std::map<std::pair<std::size_t, int>, std::size_t> group_of;
  std::vector<std::vector<std::size_t>> members;
  for (std::size_t i = 0; i < d.subset.size(); ++i) {
    const auto [it, added] = group_of.try_emplace({p.plateau[i], d.subset[i]}, members.size());
    if (added) members.emplace_back();
    members[it->second].push_back(i);
  }
  for (std::size_t g = 0; g < members.size(); ++g) {
    if (d.subset[members[g][0]] != subset) continue;
    const std::size_t point = 6 * g;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j = 0; j < 6; ++j) mean += points.inputs.col(static_cast<Eigen::Index>(point + j)) / 6.0;
    double cubes = 0, radius = 0;
    for (std::size_t i : members[g]) {
      const double r = (d.inputs.col(static_cast<Eigen::Index>(i)) - mean).norm();
      cubes += r * r * r;
      radius = std::max(radius, r);
    }
    for (int j = 0; j < 6; ++j) {
      const Eigen::Index k = static_cast<Eigen::Index>(point + j);
      const double r = (points.inputs.col(k) - mean).norm();
      cubes += points.weight[static_cast<std::size_t>(k)] * r * r * r;
      radius = std::max(radius, r);
    }
    const Eigen::Vector3d target = points.targets.col(static_cast<Eigen::Index>(point));
    // |e| within the spread, and |d^k e| for k = 1..3.
    const double e0 = (net.forward(mean) - target).norm() + w2 * omega * radius;
    double e[4] = {e0, 0, 0, 0};
    for (int k = 1; k <= 3; ++k) e[k] = w2 * c[k] * std::pow(omega, k);
    b.sse += (2 * e[0] * e[3] + 6 * e[1] * e[2]) / 6 * cubes;
    // |d^q phi_j| for q = 0..3, phi_j = dy/dtheta_j; then sum_k C(3,k) |d^k e| |d^(3-k) phi_j|.
    auto add = [&](Eigen::Index j, const double phi[4]) {
      const double m3 = e[0] * phi[3] + 3 * e[1] * phi[2] + 3 * e[2] * phi[1] + e[3] * phi[0];
      b.jte[j] += m3 / 6 * cubes;
    };
    for (int h = 0; h < H; ++h) {
      const double wh = W1.row(h).norm(), out = W2.col(h).norm();
      for (int i = 0; i < 3; ++i) {
        const double x = std::abs(mean[i]) + radius;
        double phi[4];
        for (int q = 0; q < 4; ++q) phi[q] = out * (c[q + 1] * std::pow(wh, q) * x + q * c[q] * std::pow(wh, q - 1));
        add(h * 3 + i, phi);  // W1(h, i)
      }
      double phi_b[4], phi_w[4];
      for (int q = 0; q < 4; ++q) phi_b[q] = out * c[q + 1] * std::pow(wh, q), phi_w[q] = c[q] * std::pow(wh, q);
      add(3 * H + h, phi_b);                                      // b1(h)
      for (int o = 0; o < 3; ++o) add(4 * H + o * H + h, phi_w);  // W2(o, h)
    }
    const double phi_c[4] = {1, 0, 0, 0};
    for (int o = 0; o < 3; ++o) add(7 * H + o, phi_c);  // b2(o)
  }
  return b;
}

TEST(RawStatistics, PointsHaveTheGroupsCountMeanAndCovariance) {
  const Plateaus p = real_noise_plateaus();
  const TrainingData points = summarise_groups(p.samples, p.plateau);
  ASSERT_EQ(points.inputs.cols() % 6, 0);
  // The first group: plateau 0, the subset of its first sample.
  const int subset = p.samples.subset[0];
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  double count = 0;
  for (std::size_t i = 0; i < p.plateau.size(); ++i)
    if (p.plateau[i] == 0 && p.samples.subset[i] == subset)
      mean += p.samples.inputs.col(static_cast<Eigen::Index>(i)), ++count;
  mean /= count;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < p.plateau.size(); ++i)
    if (p.plateau[i] == 0 && p.samples.subset[i] == subset) {
      const Eigen::Vector3d delta = p.samples.inputs.col(static_cast<Eigen::Index>(i)) - mean;
      cov += delta * delta.transpose();
    }
  double weight = 0;
  Eigen::Vector3d pmean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d pcov = Eigen::Matrix3d::Zero();
  for (Eigen::Index k = 0; k < 6; ++k) {
    weight += points.weight[static_cast<std::size_t>(k)];
    pmean += points.weight[static_cast<std::size_t>(k)] * points.inputs.col(k);
    EXPECT_EQ(points.subset[static_cast<std::size_t>(k)], subset);
    EXPECT_EQ(points.targets.col(k), p.samples.targets.col(0));
  }
  pmean /= weight;
  for (Eigen::Index k = 0; k < 6; ++k) {
    const Eigen::Vector3d delta = points.inputs.col(k) - pmean;
    pcov += points.weight[static_cast<std::size_t>(k)] * delta * delta.transpose();
  }
  EXPECT_DOUBLE_EQ(weight, count);
  EXPECT_LT((pmean - mean).norm(), 1e-15);
  EXPECT_LT((pcov - cov).cwiseAbs().maxCoeff(), 1e-12 * cov.cwiseAbs().maxCoeff());
  EXPECT_GT(cov.diagonal().minCoeff(), 0.0);  // the real noise spreads every axis
  // Every sample is in one group: the weights add up to the count of samples.
  double all = 0;
  for (double w : points.weight) all += w;
  EXPECT_NEAR(all, static_cast<double>(p.plateau.size()), 1e-9);
  // A group whose samples differ in target is refused.
  TrainingData bad = p.samples;
  bad.targets(0, 1) += 0.5;
  EXPECT_THROW(summarise_groups(bad, p.plateau), Error);
}

TEST(RawStatistics, LossAndGradientMatchThePerSampleSumsWithinTheThirdOrderBound) {
  const Plateaus p = real_noise_plateaus();
  const TrainingData points = summarise_groups(p.samples, p.plateau);
  // The same counts at the groups' means alone: weighted plateau means, without the noise's
  // second-order term.
  TrainingData at_means = points;
  for (Eigen::Index g = 0; g < points.inputs.cols(); g += 6) {
    const Eigen::Vector3d mean = points.inputs.middleCols(g, 6).rowwise().mean();
    for (Eigen::Index j = 0; j < 6; ++j) at_means.inputs.col(g + j) = mean;
  }
  Network net({3, 5, 3});
  net.initialise(1);
  for (int stage = 0; stage < 2; ++stage) {
    if (stage == 1) {  // and at a trained network, where the errors are small
      TrainOptions o;
      o.max_epochs = 60;
      train(net, points, o);
    }
    for (int subset = 0; subset < 3; ++subset) {
      const NormalEquations exact = normal_equations(net, p.samples, subset);
      const NormalEquations stats = normal_equations(net, points, subset);
      const Bound bound = third_order_bound(net, p, points, subset);
      const double sse_diff = std::abs(exact.sse - stats.sse);
      EXPECT_LE(sse_diff, bound.sse) << "stage " << stage << " subset " << subset;
      for (Eigen::Index j = 0; j < exact.Jte.size(); ++j)
        EXPECT_LE(std::abs(exact.Jte[j] - stats.Jte[j]), bound.jte[j] + 1e-12 * std::abs(exact.Jte[j]))
            << "stage " << stage << " subset " << subset << " weight " << j;
      // The bound is rigorous and loose (it takes |x - m|^3 where the real noise, nearly
      // symmetric, mostly cancels): below 5 % of the SSE even at the trained network (2 % measured,
      // 1e-8 of it at the start). The difference itself is far smaller: below 1e-4 of the SSE
      // (1.1e-5 at most measured). The means alone miss the noise's second-order term, which at
      // the trained network is two thirds of the SSE (measured): at least 100 times the
      // statistics' difference.
      EXPECT_LT(bound.sse, 0.05 * exact.sse) << "stage " << stage << " subset " << subset;
      EXPECT_LT(sse_diff, 1e-4 * exact.sse) << "stage " << stage << " subset " << subset;
      EXPECT_GT(sse_diff, 0.0);  // and an approximation it is: the two differ
      const double means_diff = std::abs(exact.sse - normal_equations(net, at_means, subset).sse);
      std::printf("stage %d subset %d: SSE %.4g, statistics differ by %.3g (bound %.3g), means alone by %.3g\n", stage,
                  subset, exact.sse, sse_diff, bound.sse, means_diff);
      EXPECT_GT(means_diff, 100 * sse_diff);
    }
  }
}

TEST(RawStatistics, StatisticsAndExactTrainingReachTheSameNetwork) {
  const Plateaus p = real_noise_plateaus();
  TrainOptions o;
  o.max_epochs = 200;
  Network exact({3, 5, 3}), stats({3, 5, 3});
  exact.initialise(2);
  stats.initialise(2);
  const TrainSummary a = train(exact, p.samples, o);
  const TrainSummary b = train(stats, summarise_groups(p.samples, p.plateau), o);
  // Judged on the samples themselves: the per-sample validation errors agree to 1 %.
  const double ea = subset_mse(exact, p.samples, 1), eb = subset_mse(stats, p.samples, 1);
  EXPECT_NEAR(eb, ea, 0.01 * ea);
  EXPECT_NEAR(b.best_epoch, a.best_epoch, 0.1 * a.best_epoch + 3);
}

}  // namespace
}  // namespace gyrocal
