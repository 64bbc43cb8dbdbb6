// The network's vector kernels: tanh against the correctly rounded value, the same bits on every
// path; the folded prediction kernel within its stated bound of exact arithmetic and within
// 1e-9 deg/s of the network evaluated exactly in double.
#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <limits>
#include <string>
#include <vector>

#include "gyrocal/core/random.hpp"
#include "gyrocal/models/nn.hpp"

#include "models/vector_kernels.hpp"

namespace gyrocal {
namespace {

using internal::VectorPath;

std::vector<VectorPath> supported_paths() {
  std::vector<VectorPath> out;
  for (VectorPath p : {VectorPath::portable, VectorPath::avx2, VectorPath::avx512})
    if (internal::vector_path_supported(p)) out.push_back(p);
  return out;
}

// One value through the array function (padded to a vector: the same operations as in an array).
double tanh_one(double z) {
  double t = 0;
  internal::tanh_array(&z, &t, 1);
  return t;
}

TEST(VectorKernels, TanhIsWithinItsStatedErrorAndTheSameOnEveryPath) {
  const std::size_t n = 2'000'001;  // an odd count: every path ends in a padded tail
  std::vector<double> z(n), ref(n), t(n);
  for (std::size_t i = 0; i < n; ++i) z[i] = -20.0 + 40.0 * static_cast<double>(i) / static_cast<double>(n - 1);
  internal::tanh_array(z.data(), ref.data(), n, VectorPath::portable);
  long double worst = 0;
  for (std::size_t i = 0; i < n; ++i)
    worst = std::max(worst, std::fabs(static_cast<long double>(ref[i]) - std::tanh(static_cast<long double>(z[i]))));
  std::printf("tanh: largest error %.3Lg against the long double value\n", worst);
  EXPECT_LE(worst, internal::kTanhMaxError);
  EXPECT_GT(worst, 0.0L);  // an approximation, measured
  for (VectorPath p : supported_paths()) {
    internal::tanh_array(z.data(), t.data(), n, p);
    EXPECT_EQ(t, ref) << internal::vector_path_name(p);
  }
  // In place, one value at a time, and at the edges: the same function.
  std::vector<double> in_place = z;
  internal::tanh_array(in_place.data(), in_place.data(), n);
  EXPECT_EQ(in_place, ref);
  EXPECT_EQ(tanh_one(z[12345]), ref[12345]);
  EXPECT_EQ(tanh_one(0.0), 0.0);
  EXPECT_EQ(tanh_one(1e300), 1.0);
  EXPECT_EQ(tanh_one(-1e300), -1.0);
  EXPECT_EQ(tanh_one(-0.3), -tanh_one(0.3));
  EXPECT_TRUE(std::isnan(tanh_one(std::numeric_limits<double>::quiet_NaN())));
}

// The trainer's sums: S += B^T B below the diagonal, against long double sums, the same bits on every
// path, the strict upper triangle untouched, and added to what S held.
TEST(VectorKernels, GramSumsAreThoseOfTheColumnsAndTheSameOnEveryPath) {
  const std::size_t rows = 8 * 37, cols = 39, ldb = rows + 8, lds = cols + 3;  // cols not a multiple of 4
  Rng rng(7, Stream::user);
  std::vector<double> B(ldb * cols);
  for (double& v : B) v = 2 * rng.uniform() - 1;
  std::vector<double> ref(lds * cols, -5.0);  // the upper triangle must stay -5, the lower gain 1
  for (std::size_t j = 0; j < cols; ++j)
    for (std::size_t i = j; i < cols; ++i) ref[j * lds + i] = 1.0;
  std::vector<double> first;
  for (VectorPath p : supported_paths()) {
    std::vector<double> S = ref;
    internal::gram_lower(B.data(), rows, cols, ldb, S.data(), lds, p);
    for (std::size_t j = 0; j < cols; ++j)
      for (std::size_t i = 0; i < cols; ++i) {
        if (i < j) {
          EXPECT_EQ(S[j * lds + i], -5.0);
          continue;
        }
        long double sum = 1.0L;
        for (std::size_t r = 0; r < rows; ++r)
          sum += static_cast<long double>(B[i * ldb + r]) * static_cast<long double>(B[j * ldb + r]);
        EXPECT_NEAR(S[j * lds + i], static_cast<double>(sum), 1e-12) << i << "," << j;
      }
    if (first.empty())
      first = S;
    else
      EXPECT_EQ(S, first) << internal::vector_path_name(p);
  }
}

// The damped normal equations' solve: A x = b for a positive definite A of the trainer's size,
// the same bits on every path, and a matrix that is not positive definite refused.
TEST(VectorKernels, CholeskySolvesAPositiveDefiniteSystemTheSameOnEveryPath) {
  for (const std::size_t n : {1UL, 3UL, 4UL, 38UL, 67UL}) {
    const std::size_t lda = n + 2;
    Rng rng(n, Stream::user);
    Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n),
                                                     [&] { return 2 * rng.uniform() - 1; });
    const Eigen::MatrixXd Aref = M * M.transpose() + 1e-3 * Eigen::MatrixXd::Identity(M.rows(), M.cols());
    Eigen::VectorXd b(M.rows());
    for (Eigen::Index i = 0; i < b.size(); ++i) b[i] = 2 * rng.uniform() - 1;
    const Eigen::VectorXd xref = Aref.llt().solve(b);
    std::vector<double> first;
    for (VectorPath p : supported_paths()) {
      std::vector<double> A(lda * n, 99.0);  // the upper triangle is not read
      for (std::size_t j = 0; j < n; ++j)
        for (std::size_t i = j; i < n; ++i)
          A[j * lda + i] = Aref(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
      std::vector<double> x(n);
      ASSERT_TRUE(internal::cholesky_solve(A.data(), n, lda, b.data(), x.data(), p));
      const Eigen::Map<const Eigen::VectorXd> xv(x.data(), static_cast<Eigen::Index>(n));
      EXPECT_LE((Aref * xv - b).norm(), 1e-9 * (1 + b.norm())) << "n=" << n;
      EXPECT_LE((xv - xref).norm(), 1e-6 * (1 + xref.norm())) << "n=" << n;
      if (first.empty())
        first = x;
      else
        EXPECT_EQ(x, first) << internal::vector_path_name(p) << " n=" << n;
    }
  }
  // Indefinite: diag(1, -1) and a singular one.
  for (VectorPath p : supported_paths()) {
    double A[4] = {1, 0, 0, -1}, b[2] = {1, 1}, x[2] = {};
    EXPECT_FALSE(internal::cholesky_solve(A, 2, 2, b, x, p));
    double S[4] = {1, 1, 1, 1};
    EXPECT_FALSE(internal::cholesky_solve(S, 2, 2, b, x, p));
  }
}

// A network of the demo's size and scale: weights of order 1, rates of +-300 deg/s.
NnModel demo_like_model(std::uint64_t seed, int hidden) {
  Network net({3, hidden, 3});
  net.initialise(seed);
  Eigen::VectorXd theta = net.parameters();
  Rng rng(seed, Stream::user);
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta[i] += 0.5 * (2 * rng.uniform() - 1);
  net.set_parameters(theta);
  MinMaxScaling in, out;
  in.min = Eigen::Vector3d(-310, -302, -296);
  in.max = Eigen::Vector3d(305, 299, 301);
  out.min = Eigen::Vector3d(-300, -300, -300);
  out.max = Eigen::Vector3d(300, 300, 300);
  return NnModel(net, in, out);
}

// The model's rate computed with long double throughout.
Eigen::Vector3d reference_rate(const NnModel& m, const Eigen::Vector3d& raw) {
  const Network& net = m.network();
  const int H = net.sizes()[1];
  const Eigen::VectorXd& th = net.parameters();
  long double u[3], t[64], y[3];
  for (int i = 0; i < 3; ++i) {
    const long double lo = m.input_scaling().min[i], hi = m.input_scaling().max[i];
    u[i] = 2 * (raw[i] - lo) / (hi - lo) - 1;
  }
  for (int h = 0; h < H; ++h) {
    long double z = th[3 * H + h];
    for (int i = 0; i < 3; ++i) z += th[3 * h + i] * u[i];
    t[h] = std::tanh(z);
  }
  Eigen::Vector3d out;
  for (int k = 0; k < 3; ++k) {
    y[k] = th[7 * H + k];
    for (int h = 0; h < H; ++h) y[k] += th[4 * H + k * H + h] * t[h];
    const long double lo = m.target_scaling().min[k], hi = m.target_scaling().max[k];
    out[k] = static_cast<double>(lo + (y[k] + 1) * (hi - lo) / 2);
  }
  return out;
}

TEST(VectorKernels, PredictionIsWithinItsBoundOfExactArithmeticOnEveryPath) {
  for (int hidden : {5, 12}) {  // 12: two shared divisions and a partial one
    const NnModel m = demo_like_model(3, hidden);
    const Network& net = m.network();
    const internal::FoldedNetwork f = internal::fold_network(
        net.parameters().data(), hidden, m.input_scaling().min.data(), m.input_scaling().max.data(),
        m.target_scaling().min.data(), m.target_scaling().max.data());
    const std::size_t n = 20'003;
    std::vector<double> x[3], y[3];
    Rng rng(9, Stream::user);
    for (int k = 0; k < 3; ++k) {
      x[k].resize(n);
      y[k].resize(n);
      for (double& v : x[k]) v = 900 * (2 * rng.uniform() - 1);  // up to three times the range
    }
    const double limit_dps = 900;
    const std::vector<double> bound = internal::predict_error_bound(f, limit_dps);
    for (int k = 0; k < 3; ++k) EXPECT_LT(bound[k], 1e-9) << "the bound itself meets 1e-9 deg/s";
    const double* in[3] = {x[0].data(), x[1].data(), x[2].data()};
    double* out[3] = {y[0].data(), y[1].data(), y[2].data()};
    for (VectorPath p : supported_paths()) {
      internal::predict_folded(f, in, out, n, p);
      double worst = 0;
      for (std::size_t s = 0; s < n; ++s) {
        const Eigen::Vector3d ref = reference_rate(m, {x[0][s], x[1][s], x[2][s]});
        const Eigen::Vector3d exact_double =
            net.forward(m.input_scaling().to_unit(Eigen::Vector3d(x[0][s], x[1][s], x[2][s])));
        const Eigen::Vector3d in_double = m.target_scaling().from_unit(exact_double);
        for (int k = 0; k < 3; ++k) {
          EXPECT_LE(std::abs(y[k][s] - ref[k]), bound[k]) << internal::vector_path_name(p) << " sample " << s;
          EXPECT_LE(std::abs(y[k][s] - in_double[k]), 1e-9) << internal::vector_path_name(p) << " sample " << s;
          worst = std::max(worst, std::abs(y[k][s] - ref[k]));
        }
      }
      std::printf("%s, %d hidden units: largest error %.3g deg/s, bound %.3g\n",
                  std::string(internal::vector_path_name(p)).c_str(), hidden, worst, bound[0]);
      EXPECT_GT(worst, 0.0);
    }
  }
}

TEST(VectorKernels, TheModelsBatchAndSingleSampleAgreeBitForBit) {
  const NnModel m = demo_like_model(4, 5);
  const std::size_t n = 70'001;  // split over the cores
  std::vector<double> x[3], y[3];
  Rng rng(10, Stream::user);
  for (int k = 0; k < 3; ++k) {
    x[k].resize(n);
    y[k].resize(n);
    for (double& v : x[k]) v = 300 * (2 * rng.uniform() - 1);
  }
  const double* in[3] = {x[0].data(), x[1].data(), x[2].data()};
  double* out[3] = {y[0].data(), y[1].data(), y[2].data()};
  m.rate_dps_batch(in, out, n);
  for (std::size_t s = 0; s < n; s += 997) {
    const Eigen::Vector3d one = m.rate_dps({x[0][s], x[1][s], x[2][s]});
    for (int k = 0; k < 3; ++k) EXPECT_EQ(one[k], y[k][s]) << s;
  }
  // In place (out is in), as compensate may call it.
  std::vector<double> z[3] = {x[0], x[1], x[2]};
  double* io[3] = {z[0].data(), z[1].data(), z[2].data()};
  m.rate_dps_batch(io, io, n);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(z[k], y[k]);
  // A NaN sample gives NaN, not a finite rate.
  const Eigen::Vector3d bad = m.rate_dps({std::nan(""), 0, 0});
  EXPECT_TRUE(std::isnan(bad[0]) && std::isnan(bad[1]) && std::isnan(bad[2]));
}

}  // namespace
}  // namespace gyrocal
