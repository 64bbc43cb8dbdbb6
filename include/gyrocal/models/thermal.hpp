// Thermal compensation: the gyro's bias as a function of its temperature, alone or in front of any
// other model (docs/thermal-calibration.md).
//
// Per axis i the thermal part is a polynomial in the temperature about a reference,
//   p_i(T) = c_i0 + c_i1 (T - tref) + ... + c_id (T - tref)^d   (deg/s),
// T clamped to [tmin, tmax], the range the fit saw. T is the log's temp column, or with a lag
// (hysteresis) that column through a first-order lag of lag_s seconds: the MEMS element trails
// the die's sensor, so its bias loops between heating and cooling against the sensor's reading.
//
// Alone, the model is rate = raw - p(T). In front of a base model (fit --thermal --base) it is
// rate = base(raw - p(T) + z), z the raw output the base maps to zero rate (its bias, for a
// linear base): the base's own bias, taken at one temperature, is replaced by p(T). Fitted to
// rate-table runs at several soaks (fit --thermal --soaks) it also has a scale part, each entry
// of the linear model's K a polynomial of T like the bias: rate = K(T)^-1 (raw - p(T)), no base.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/models/model.hpp"

namespace gyrocal {

struct ThermalCorrection {
  double tref_c = 25, tmin_c = 25, tmax_c = 25;
  double lag_s = 0;                                                // 0: the temp column as it is
  Eigen::MatrixXd coefficients_dps = Eigen::MatrixXd::Zero(3, 1);  // row per axis, column k: (T - tref)^k
  Eigen::MatrixXd standard_errors_dps = Eigen::MatrixXd::Zero(3, 1);
  Eigen::Vector3d zero_dps = Eigen::Vector3d::Zero();  // z: added back for a base model
  // The scale part (empty without one): row 3 i + j holds K(i, j)'s coefficients, as the bias's.
  Eigen::MatrixXd scale_coefficients;
  bool has_scale() const { return scale_coefficients.size() > 0; }
  Eigen::Matrix3d K(double temp_c) const;  // clamped; the identity without a scale part

  int degree() const { return static_cast<int>(coefficients_dps.cols()) - 1; }
  // p(T) at a temperature already lagged (clamped here): the bias the model removes.
  Eigen::Vector3d bias_dps(double temp_c) const;
  // What is subtracted from the raw output: p(T) - z.
  Eigen::Vector3d offset_dps(double temp_c) const { return bias_dps(temp_c) - zero_dps; }
};

// The state of compensation through a log, block after block: the lag's temperature and the
// samples clamped into the range.
struct ThermalState {
  bool started = false;
  double lagged_c = 0, last_t_s = 0;
  std::size_t below = 0, above = 0;  // samples under tmin and over tmax
  std::vector<double> scratch;       // the block's temperatures, reused
  // The warning for samples outside [tmin, tmax] (empty when none were).
  std::string clamp_warning(const ThermalCorrection& c, const std::string& source) const;
};

// Removes the thermal offset from gx, gy, gz of n samples in place (and with a scale part applies
// K(T)^-1): temp_c from the log, t_s its times (used by the lag only).
void remove_thermal_offset(const ThermalCorrection& c,
                           const double* t_s,
                           const double* temp_c,
                           double* const g[3],
                           std::size_t n,
                           ThermalState& state);

// The compensated rate of one raw output held at one temperature (a plateau's mean): the thermal
// part applied without its lag (a held temperature is its own lagged value), then the model.
Eigen::Vector3d rate_at_temperature_dps(const Model& model, const Eigen::Vector3d& raw_dps, double temp_c);

// A lag's factor for a step of dt_s: 1 - exp(-dt / lag), computed without exp for small steps.
double lag_step(double dt_s, double lag_s);

class ThermalModel final : public Model {
 public:
  // base may be null (the thermal part alone).
  ThermalModel(ThermalCorrection correction, std::unique_ptr<Model> base);

  static constexpr const char* kType = "thermal";
  std::string type() const override { return kType; }
  // The rate of a raw output from which thermal_correction()'s offset has already been removed:
  // the base model's (raw itself without one). Compensation with temperature goes through
  // remove_thermal_offset first (compensate, validate, export do).
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  using Model::rate_dps_batch;
  void rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned threads) const override;
  bool reports_blind() const override { return base_ && base_->reports_blind(); }
  unsigned blind_axes(const Eigen::Vector3d& raw_dps) const override;
  void rate_dps_batch_flagged(
      const double* const in[3], double* const out[3], unsigned* blind, std::size_t n, unsigned threads) const override;
  const AccelCorrection* accel_correction() const override { return base_ ? base_->accel_correction() : nullptr; }
  const ThermalCorrection* thermal_correction() const override { return &c_; }
  std::size_t parameter_count() const override;
  Json to_json() const override;
  std::string summary() const override;

  const Model* base() const { return base_.get(); }
  const ThermalCorrection& correction() const { return c_; }
  // What the fit measured, carried in the file for the record (see ThermalFitReport).
  Json fit_record = Json::object();

  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

 private:
  ThermalCorrection c_;
  std::unique_ptr<Model> base_;
};

// The raw output a model maps to zero rate (its bias for a linear model), by Newton's method on
// the model's own evaluation; throws when it does not converge.
Eigen::Vector3d zero_rate_raw_dps(const Model& model);

}  // namespace gyrocal
