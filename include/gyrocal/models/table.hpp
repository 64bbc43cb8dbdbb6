// The table model: per axis, a monotone piecewise-linear inverse of the calibration curve
// through the plateau means (the scale tables production IMUs store), with the cross-axis terms
// of the linear model.
//
// For axis i the knots are (output, rate) pairs of the plateaus about that axis, with the other
// axes' cross-axis contributions removed, made monotone by pooling adjacent violators. Points the
// gyro does not sense (output more than 50 % from the linear model's prediction) define a blind
// zone: outputs within 3 standard deviations of the zero-rate output map to zero rate, and the
// model reports the zone. Outside the table the end segments are extended.
#pragma once

#include <array>
#include <memory>

#include "gyrocal/models/model.hpp"

namespace gyrocal {

struct AxisTable {
  std::vector<double> output_dps, rate_dps;      // knots, output strictly increasing
  double blind_low_dps = 0, blind_high_dps = 0;  // rates the gyro does not sense (0, 0: none)
  double blind_band_dps = 0;                     // outputs within this of the zero-rate output map to 0
};

// The outputs of an axis's blind band, from its first zero-rate knot to the last of their run (the
// fit splits the zero knot in two); false when the axis has none.
bool blind_band_outputs(const AxisTable& axis, double* low_dps, double* high_dps);

class TableModel final : public Model {
 public:
  TableModel(const Eigen::Vector3d& bias_dps, const Eigen::Matrix3d& K, std::array<AxisTable, 3> axes);
  static constexpr const char* kType = "table";  // its name in files and flags
  std::string type() const override { return kType; }
  // By the runtime's kernel (runtime::f64::table), the code every exported header carries.
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  std::size_t parameter_count() const override;
  bool reports_blind() const override;
  unsigned blind_axes(const Eigen::Vector3d& raw_dps) const override;
  void rate_dps_batch_flagged(const double* const in[3],
                              double* const out[3],
                              unsigned* blind,
                              std::size_t n,
                              unsigned threads) const override;  // one solve per sample for both
  Json to_json() const override;
  std::string summary() const override;
  // True when the output of axis i lies in that axis' blind band (its rate is reported as 0).
  bool blind(int axis, double corrected_output_dps) const;
  const Eigen::Vector3d& bias_dps() const { return bias_dps_; }
  const Eigen::Matrix3d& K() const { return K_; }
  const Eigen::Matrix3d& K_inv() const { return K_inv_; }
  const AxisTable& axis(int i) const { return axes_[static_cast<std::size_t>(i)]; }
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  // The rates, and in *blind the axes whose corrected output lies in the blind band.
  Eigen::Vector3d solve(const Eigen::Vector3d& raw_dps, unsigned* blind) const;
  Eigen::Vector3d bias_dps_;
  Eigen::Matrix3d K_, K_inv_;
  std::array<AxisTable, 3> axes_;
  struct Kernel;  // the runtime's table structure and the knots it points to, shared by copies
  std::shared_ptr<const Kernel> kernel_;
};

TableModel fit_table(const PlateauTable& means);
ModelType table_model_type();

}  // namespace gyrocal
