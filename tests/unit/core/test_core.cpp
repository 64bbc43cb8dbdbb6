#include <Eigen/Core>
#include <Eigen/LU>
#include <atomic>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>
#include <vector>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/lsq.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/stats.hpp"
#include "gyrocal/core/text.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(ParallelFor, RunsEveryIndexOnceWhateverTheThreads) {
  for (unsigned threads : {1u, 2u, 7u, 0u}) {
    std::vector<std::atomic<int>> runs(1000);
    parallel_for(runs.size(), threads, [&](std::size_t i) { ++runs[i]; });
    for (std::size_t i = 0; i < runs.size(); ++i) ASSERT_EQ(runs[i].load(), 1) << i << ", threads " << threads;
  }
  int calls = 0;
  parallel_for(0, 4, [&](std::size_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(ParallelFor, OneThreadIsAPlainLoopOnTheCaller) {
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<std::size_t> order;
  parallel_for(5, 1, [&](std::size_t i) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(i);
  });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
}

TEST(ParallelFor, TheFirstExceptionReachesTheCallerAndStopsTheLoop) {
  for (unsigned threads : {1u, 3u}) {
    std::atomic<int> started{0};
    std::atomic<bool> thrown{false};
    try {
      parallel_for(100000, threads, [&](std::size_t i) {
        ++started;
        if (i == 10) {
          thrown = true;
          throw std::runtime_error("index 10 failed");
        }
        // Every index after 10 takes long enough for the failure to be seen before the next starts,
        // whatever the machine's load.
        if (i > 10) {
          while (!thrown) std::this_thread::yield();
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
      });
      ADD_FAILURE() << "no exception, threads " << threads;
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "index 10 failed");
    }
    // Indices still running when it threw may finish; no new ones start.
    EXPECT_LT(started.load(), 50) << "threads " << threads;
  }
  // An Error keeps its kind on the way.
  test::expect_error(
      [] {
        parallel_for(8, 2, [](std::size_t i) {
          if (i == 5) throw_usage("bad setting");
        });
      },
      {"bad setting"}, ErrorKind::usage);
}

TEST(ParallelFor, ChunksCoverTheRangeInOrder) {
  std::size_t next = 0;
  for (std::size_t c = 0; c < 7; ++c) {
    const auto [first, last] = chunk_bounds(100, 7, c);
    EXPECT_EQ(first, next);
    EXPECT_GE(last - first, 14u);
    EXPECT_LE(last - first, 15u);
    next = last;
  }
  EXPECT_EQ(next, 100u);
}

TEST(LeastSquares, RecoversALineAndReportsRankAndCondition) {
  Eigen::MatrixXd A(4, 2);
  A << 1, 0, 1, 1, 1, 2, 1, 3;
  const Eigen::VectorXd y = A * Eigen::Vector2d(0.5, 2.0);
  for (LsqMethod method : {LsqMethod::svd, LsqMethod::qr}) {
    const LsqSolution s = least_squares(A, y, method);
    EXPECT_TRUE(s.full_rank());
    EXPECT_EQ(s.rank, 2);
    EXPECT_TRUE(test::matrix_near(s.x, Eigen::Vector2d(0.5, 2.0), 1e-12));
    EXPECT_GT(s.condition_number, 1.0);
    EXPECT_LT(s.condition_number, 10.0);
  }
  // The SVD's covariance is (A^T A)^-1.
  const LsqSolution s = least_squares(A, y);
  EXPECT_TRUE(test::matrix_near(s.unscaled_covariance, (A.transpose() * A).inverse(), 1e-12));
}

TEST(LeastSquares, ARankDeficientDesignIsReported) {
  Eigen::MatrixXd A(3, 2);
  A << 1, 2, 2, 4, 3, 6;  // the second column is twice the first
  const LsqSolution s = least_squares(A, Eigen::Vector3d(1, 2, 3));
  EXPECT_FALSE(s.full_rank());
  EXPECT_EQ(s.rank, 1);
  EXPECT_GT(s.condition_number, 1e15);
  EXPECT_FALSE(least_squares(Eigen::MatrixXd::Ones(1, 2), Eigen::VectorXd::Ones(1)).full_rank());  // too few rows
}

TEST(LeastSquares, SolvesWhatTheNormalEquationsCannot) {
  // Lauchli's matrix: A^T A = [[1 + e^2, 1], [1, 1 + e^2]] rounds to singular for e = 1e-9
  // (e^2 is below the double's epsilon), while A itself has condition ~ 1.4e9.
  const double e = 1e-9;
  Eigen::MatrixXd A(3, 2);
  A << 1, 1, e, 0, 0, e;
  const Eigen::Vector2d x_true(1.0, -1.0);
  const Eigen::VectorXd y = A * x_true;
  const Eigen::Matrix2d AtA = A.transpose() * A;
  EXPECT_EQ(AtA(0, 0), 1.0);  // the information in e is gone
  const LsqSolution s = least_squares(A, y);
  EXPECT_TRUE(s.full_rank());
  EXPECT_TRUE(test::matrix_near(s.x, x_true, 1e-6));
}

TEST(Quantiles, FollowHyndmanAndFanType7) {
  EXPECT_EQ(quantile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_EQ(quantile({4, 1, 3, 2}, 0.25), 1.75);
  EXPECT_EQ(quantile({4, 1, 3, 2}, 0.0), 1.0);
  EXPECT_EQ(quantile({4, 1, 3, 2}, 1.0), 4.0);
  EXPECT_EQ(quantile_sorted({7}, 0.3), 7.0);
  EXPECT_EQ(upper_median({5, 1, 4, 2}), 4.0);  // the upper of the two middle values
  EXPECT_EQ(upper_median({3, 9, 1}), 3.0);
  EXPECT_EQ(upper_median({}), 0.0);
}

TEST(RunningStats, MatchesTheTwoPassFormulas) {
  RunningStats s;
  const std::vector<double> x = {1e9 + 1, 1e9 + 2, 1e9 + 4, 1e9 + 7};
  for (double v : x) s.add(v);
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 1e9 + 3.5);
  // (2.5^2 + 1.5^2 + 0.5^2 + 3.5^2) / 3 = 7. Each deviation carries the rounding of a value near
  // 1e9 (its ulp is 1.2e-7), so the variance is good to about 2 * 3.5 * 1.2e-7 ~ 1e-6; the
  // one-pass sum of squares (n sum x^2 - (sum x)^2) loses everything to cancellation.
  EXPECT_NEAR(s.variance(), 7.0, 1e-6);
  double sum = 0, sum2 = 0;
  for (double v : x) sum += v, sum2 += v * v;
  EXPECT_GT(std::abs((sum2 - sum * sum / 4) / 3 - 7.0), 1.0);
}

enum class Colour { red, green };
constexpr EnumTable<Colour, 3> kColours{"colour",
                                        {{{Colour::red, "red"}, {Colour::green, "green"}, {Colour::red, "r"}}}};

TEST(EnumTable, NamesAliasesAndTheMessage) {
  EXPECT_EQ(kColours.name(Colour::green), "green");
  EXPECT_EQ(kColours.name(Colour::red), "red");  // the first entry is the name
  EXPECT_EQ(kColours.parse("r"), Colour::red);
  EXPECT_FALSE(kColours.find("Red").has_value());
  EXPECT_EQ(kColours.expected(), "red or green");  // aliases are not listed
  test::expect_error([] { kColours.parse("blue"); }, {"unknown colour 'blue': expected red or green"},
                     ErrorKind::usage);
  constexpr EnumTable<Colour, 2> any_case{"colour", {{{Colour::red, "R5"}, {Colour::green, "R10"}}}, true};
  EXPECT_EQ(any_case.parse("r10"), Colour::green);
}

TEST(SplitList, TrimsBlanksAndKeepsEmptyItems) {
  EXPECT_EQ(split_list(" outer , middle,inner "), (std::vector<std::string>{"outer", "middle", "inner"}));
  EXPECT_EQ(split_list("a,,b"), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(split_list("a,"), (std::vector<std::string>{"a", ""}));
  EXPECT_TRUE(split_list("").empty());
  EXPECT_EQ(split_list("1;2", ';'), (std::vector<std::string>{"1", "2"}));
}

TEST(MatrixNear, ReportsTheWorstEntry) {
  const Eigen::Matrix2d a = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d b = a;
  EXPECT_TRUE(test::matrix_near(a, b, 0.0));
  b(1, 0) = 0.25;
  const ::testing::AssertionResult r = test::matrix_near(a, b, 0.1);
  ASSERT_FALSE(r);
  EXPECT_NE(std::string(r.message()).find("entry (1, 0) is off by 0.25"), std::string::npos) << r.message();
  EXPECT_FALSE(test::matrix_near(a, Eigen::Matrix3d::Identity(), 1.0));
}

}  // namespace
}  // namespace gyrocal
