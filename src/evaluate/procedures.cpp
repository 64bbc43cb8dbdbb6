#include "gyrocal/evaluate/procedures.hpp"

#include <Eigen/QR>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/models/handheld.hpp"
#include "gyrocal/plan/plan.hpp"
#include "gyrocal/plan/procedure.hpp"
#include "gyrocal/segment/segment.hpp"
#include "gyrocal/sim/handheld.hpp"
#include "gyrocal/sim/sim.hpp"

namespace gyrocal {

FrameTruth truth_in_frame(const Eigen::Vector3d& gyro_bias_dps,
                          const Eigen::Matrix3d& gyro_S,
                          const Eigen::Vector3d& accel_bias_mps2,
                          const Eigen::Matrix3d& accel_S,
                          ProcedureKind procedure) {
  FrameTruth t{gyro_bias_dps, gyro_S, accel_bias_mps2, accel_S};
  if (procedure == ProcedureKind::multi_position) {
    // accel_S = L Q: the QR factorisation of accel_S^T = Q^T L^T, signs fixed so that diag(L) > 0.
    const Eigen::HouseholderQR<Eigen::Matrix3d> qr(accel_S.transpose());
    Eigen::Matrix3d Qt = qr.householderQ();
    Eigen::Matrix3d R = qr.matrixQR().triangularView<Eigen::Upper>();
    for (int i = 0; i < 3; ++i)
      if (R(i, i) < 0) {
        R.row(i) *= -1;
        Qt.col(i) *= -1;
      }
    t.accel_K = R.transpose();
    t.gyro_K = gyro_S * Qt;  // S_g Q^T, Q = Qt^T
  }
  return t;
}

namespace {

// The RMS of the errors added to it.
struct Rms {
  double sum = 0;
  std::size_t n = 0;
  void add(double e) {
    sum += e * e;
    ++n;
  }
  double value() const { return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0; }
};

// One sensor's errors: bias, scale factors (relative), cross-axis terms.
struct SensorErrors {
  Rms bias, scale, cross;
  // lower_only: the frame fixes the upper triangle at 0, which is then no error.
  void add(const Eigen::Vector3d& b,
           const Eigen::Matrix3d& K,
           const Eigen::Vector3d& bt,
           const Eigen::Matrix3d& Kt,
           bool lower_only = false) {
    for (int i = 0; i < 3; ++i) {
      bias.add(b[i] - bt[i]);
      for (int j = 0; j < 3; ++j)
        if (i == j)
          scale.add((K(i, i) - Kt(i, i)) / Kt(i, i));
        else if (!lower_only || j < i)
          cross.add(K(i, j) - Kt(i, j));
    }
  }
};

struct Pool {
  SensorErrors gyro, accel;
  bool has_accel = false;
  double session_s = 0;

  ParameterErrors result() const {
    ParameterErrors e;
    e.gyro_bias_dps = gyro.bias.value();
    e.gyro_scale = gyro.scale.value();
    e.gyro_cross = gyro.cross.value();
    if (has_accel) {
      e.accel_bias_mps2 = accel.bias.value();
      e.accel_scale = accel.scale.value();
      e.accel_cross = accel.cross.value();
    }
    e.session_s = session_s;
    return e;
  }
};

}  // namespace

void ProcedureComparisonOptions::validate() const {
  if (!(seeds >= 1 && seeds <= 1000)) throw_usage("--seeds: expected 1 to 1000");
  if (!(pose_error_deg >= 0 && pose_error_deg <= 30)) throw_usage("--pose-error-deg: expected 0 to 30 deg");
  if (!(hold_s >= 5 && hold_s <= 3600)) throw_usage("--hold-s: expected 5 to 3600 s");
}

ProcedureComparison compare_procedures(const DeviceProfile& profile, const ProcedureComparisonOptions& o) {
  o.validate();
  if (!profile.accel.present)
    throw_usage(fmt::format("device '{}' has no accelerometer: the hand-held procedures need one", profile.name));
  // One bias and one K to compare with: the warm-up's temperature rise would move both during
  // the long rate-table run, so the device is compared without it.
  DeviceProfile device = profile;
  device.gyro.temp_rise_c = 0;
  ProcedureComparison c;
  c.device = device.name;
  c.seeds = o.seeds;
  c.pose_error_deg = o.pose_error_deg;
  Pool table, fer, mp;
  // The rate table: R5 from 1 to 75 deg/s about every frame.
  SeriesPlanOptions so;
  so.timing.hold_s = o.hold_s;
  so.timing.accel_dps2 = std::min(so.timing.accel_dps2, device.table.max_accel_dps2);
  const RatePlan plan = make_series_plan(so);
  table.session_s = plan.duration_s();
  ProcedureOptions fo;
  fo.kind = ProcedureKind::ferraris;
  const Procedure ferraris = make_procedure(fo);
  fer.session_s = ferraris.duration_s();
  ProcedureOptions mo;
  mo.kind = ProcedureKind::multi_position;
  const Procedure multi = make_procedure(mo);
  mp.session_s = multi.duration_s();
  const FrameTruth tf = truth_in_frame(device.gyro.bias_dps, device.gyro.scale_misalignment, device.accel.bias_mps2,
                                       device.accel.scale_misalignment, ProcedureKind::ferraris);
  const FrameTruth tm = truth_in_frame(device.gyro.bias_dps, device.gyro.scale_misalignment, device.accel.bias_mps2,
                                       device.accel.scale_misalignment, ProcedureKind::multi_position);
  for (std::size_t k = 0; k < o.seeds; ++k) {
    const std::uint64_t seed = k + 1;
    {
      SimOptions so2(seed);
      const RateLog log = simulate(plan, device, so2);
      const LinearModel m = fit_linear(segment(log, nullptr).table);
      table.gyro.add(m.bias_dps(), m.K(), device.gyro.bias_dps, device.linear_K());
    }
    HandheldOptions ho;
    ho.seed = seed;
    ho.pose_error_deg = o.pose_error_deg;
    for (int which = 0; which < 2; ++which) {
      HandheldFitOptions hf;
      hf.procedure = which == 0 ? ProcedureKind::ferraris : ProcedureKind::multi_position;
      const HandheldFit f = fit_handheld(simulate_handheld(which == 0 ? ferraris : multi, device, ho), hf);
      const FrameTruth& t = which == 0 ? tf : tm;
      Pool& p = which == 0 ? fer : mp;
      const AccelCorrection& a = *f.model.accel_correction();
      p.gyro.add(f.model.bias_dps(), f.model.K(), t.gyro_bias_dps, t.gyro_K);
      p.accel.add(a.bias_mps2, a.K, t.accel_bias_mps2, t.accel_K, which == 1);
      p.has_accel = true;
    }
    if (o.progress) o.progress(static_cast<double>(k + 1) / static_cast<double>(o.seeds));
  }
  c.rate_table = table.result();
  c.ferraris = fer.result();
  c.multi_position = mp.result();
  return c;
}

std::string procedure_comparison_table(const ProcedureComparison& c) {
  std::string s = fmt::format(
      "Device {}, {} seeds, hand-held poses {:g} deg off (1 sigma); RMS error against the truth, smaller is better\n\n",
      c.device, c.seeds, c.pose_error_deg);
  s += "| parameter | rate table | ferraris | multi-position | best |\n|---|---:|---:|---:|---|\n";
  const char* names[] = {"rate table", "ferraris", "multi-position"};
  auto row = [&](const char* what, double a, double b, double m, const char* fmtstr, double scale) {
    const double v[3] = {a, b, m};
    int best = -1;
    for (int i = 0; i < 3; ++i)
      if (v[i] >= 0 && (best < 0 || v[i] < v[best])) best = i;
    auto cell = [&](double x) { return x < 0 ? std::string("-") : fmt::format(fmt::runtime(fmtstr), x * scale); };
    s += fmt::format("| {} | {} | {} | {} | {} |\n", what, cell(a), cell(b), cell(m), best >= 0 ? names[best] : "");
  };
  row("gyro bias, deg/s", c.rate_table.gyro_bias_dps, c.ferraris.gyro_bias_dps, c.multi_position.gyro_bias_dps,
      "{:.4f}", 1);
  row("gyro scale, %", c.rate_table.gyro_scale, c.ferraris.gyro_scale, c.multi_position.gyro_scale, "{:.3f}", 100);
  row("gyro cross-axis, % (K_ij)", c.rate_table.gyro_cross, c.ferraris.gyro_cross, c.multi_position.gyro_cross,
      "{:.3f}", 100);
  row("accel bias, m/s^2", c.rate_table.accel_bias_mps2, c.ferraris.accel_bias_mps2, c.multi_position.accel_bias_mps2,
      "{:.4f}", 1);
  row("accel scale, %", c.rate_table.accel_scale, c.ferraris.accel_scale, c.multi_position.accel_scale, "{:.3f}", 100);
  row("accel cross-axis, % (K_a ij)", c.rate_table.accel_cross, c.ferraris.accel_cross, c.multi_position.accel_cross,
      "{:.3f}", 100);
  s += fmt::format("| logged time per calibration, s | {:.0f} | {:.0f} | {:.0f} | |\n", c.rate_table.session_s,
                   c.ferraris.session_s, c.multi_position.session_s);
  return s;
}

}  // namespace gyrocal
