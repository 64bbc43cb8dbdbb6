#include <Eigen/Dense>
#include <cmath>

#include "gyrocal/models/linear.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/sim.hpp"

#include "support/helpers.hpp"

namespace gyrocal {
namespace {

TEST(Linear, SimulateThenRecoverBiasAndK) {
  // A device whose whole chain is linear: b + S R_mount w, with white noise, quantisation and
  // the DLPF. The mounting misalignment and cross-axis terms make K full.
  DeviceProfile d = test::clean_device();
  d.table.mount_misalignment_deg = {0.3, -0.2, 0.5};
  SeriesPlanOptions po;
  po.timing.hold_s = 30;
  const RatePlan plan = make_series_plan(po);
  const RateLog log = simulate(plan, d, SimOptions(7));
  const SegmentResult seg = segment(log, &plan);
  const LinearModel m = fit_linear(seg.table);

  // Tolerance from the noise: a plateau mean of n samples of white noise of density N at fs has
  // sigma_p = N sqrt(fs / 2) / sqrt(n) (the quantisation step adds q^2 / 12 per sample); the
  // least-squares estimates then have sigma_p^2 (A^T A)^-1 on the diagonal. Allow 5 sigma.
  const double N = d.gyro.noise_density_dps_rthz[0], fs = d.gyro.sample_rate_hz, q = 1 / d.gyro.lsb_per_dps;
  const double n = static_cast<double>(seg.table.rows[1].n);
  const double sigma_p = std::sqrt((N * N * fs / 2 + q * q / 12) / n);
  Eigen::MatrixXd A(static_cast<long>(seg.table.rows.size()), 4);
  for (std::size_t r = 0; r < seg.table.rows.size(); ++r)
    A.row(static_cast<long>(r)) << 1, seg.table.rows[r].true_dps.transpose();
  const Eigen::Matrix4d cov = (A.transpose() * A).inverse() * sigma_p * sigma_p;
  Eigen::Matrix3d K_tolerance;
  for (int j = 0; j < 3; ++j) K_tolerance.col(j).setConstant(5 * std::sqrt(cov(j + 1, j + 1)));
  EXPECT_TRUE(test::matrix_near(m.bias_dps(), d.gyro.bias_dps, 5 * std::sqrt(cov(0, 0))));
  EXPECT_TRUE(test::matrix_near(m.K(), d.linear_K(), K_tolerance));
  // The fit's own standard errors agree with the noise model within a factor of 2.
  EXPECT_GT(m.bias_sd_dps[0], 0.5 * std::sqrt(cov(0, 0)));
  EXPECT_LT(m.bias_sd_dps[0], 2.0 * std::sqrt(cov(0, 0)) + 1e-4);
  EXPECT_EQ(m.plateaus, 69u);
  EXPECT_GT(m.condition_number, 1.0);
  EXPECT_LT(m.condition_number, 100.0);
}

TEST(Linear, CompensationInvertsTheModel) {
  const Eigen::Vector3d b(0.3, -0.2, 0.1);
  Eigen::Matrix3d K;
  K << 1.18, 0.003, -0.036, -0.0014, 1.115, -0.0029, 0.0001, 0.0009, 1.1075;
  const LinearModel m(b, K);
  const Eigen::Vector3d w(12.5, -3.25, 70);
  EXPECT_LT((m.rate_dps(b + K * w) - w).norm(), 1e-12);
  // The batch path gives the same bits as the single-sample path (both the runtime kernel).
  std::vector<double> x = {1, 2, 3}, y = {-4, 5, 0}, z = {0.5, 0, -9};
  std::vector<double> ox(3), oy(3), oz(3);
  const double* in[3] = {x.data(), y.data(), z.data()};
  double* out[3] = {ox.data(), oy.data(), oz.data()};
  m.rate_dps_batch(in, out, 3);
  for (std::size_t r = 0; r < 3; ++r) {
    const Eigen::Vector3d e = m.rate_dps(Eigen::Vector3d(x[r], y[r], z[r]));
    EXPECT_EQ(ox[r], e[0]);
    EXPECT_EQ(oy[r], e[1]);
    EXPECT_EQ(oz[r], e[2]);
  }
}

TEST(Linear, RefusesADesignThatCannotDetermineK) {
  PlateauTable one_frame;
  one_frame.source = "means.csv";
  for (double r : {0.0, 10.0, -10.0, 40.0, -40.0, 75.0}) {
    Plateau p;
    p.axis = 0;
    p.rate_dps = r;
    p.true_dps = {r, 0, 0};
    p.raw_dps = {1.18 * r, 0, 0};
    one_frame.rows.push_back(p);
  }
  test::expect_error([&] { fit_linear(one_frame); },
                     {"means.csv", "cannot determine K", "middle (y), inner (z)", "all three frames"});
  PlateauTable few = one_frame;
  few.rows.resize(2);
  few.rows[0].true_dps = {0, 5, 0};
  few.rows[1].true_dps = {0, 0, 5};
  few.rows.push_back(one_frame.rows[1]);
  test::expect_error([&] { fit_linear(few); }, {"from 3 plateaus", "at least 5"});
  // Rates that move together: the middle frame always turns with the outer one.
  PlateauTable tied = one_frame;
  for (Plateau& p : tied.rows) p.true_dps = {p.rate_dps, p.rate_dps, 0};
  tied.rows.push_back(tied.rows[1]);
  tied.rows.back().true_dps = {0, 0, 3};
  test::expect_error([&] { fit_linear(tied); }, {"rank deficient"});
}

}  // namespace
}  // namespace gyrocal
