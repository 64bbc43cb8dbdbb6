// Model: anything that maps a raw gyro output vector to a rate vector.
//
// Every model can be written to and read from JSON ("format": "gyrocal.model/1", "type": NAME)
// and is fitted from plateau means. New model types plug in through the registry: a name, a
// fitting function and a reader. The command line picks one by name (`gyrocal fit --model NAME`),
// and validate / compensate take any model file.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gyrocal/core/json.hpp"
#include "gyrocal/log/log.hpp"
#include "gyrocal/segment/plateau.hpp"

namespace gyrocal {

// The accelerometer part of a model fitted to a hand-held session: f = K^-1 (a - b), f the
// specific force in the calibrated frame (m/s^2), and optionally the gyro's g-sensitivity G
// (deg/s per m/s^2), removed from the raw gyro output as G f before the gyro is compensated.
struct AccelCorrection {
  Eigen::Vector3d bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d K_inv = Eigen::Matrix3d::Identity();
  bool has_g_sensitivity = false;
  Eigen::Matrix3d g_sensitivity_dps_per_mps2 = Eigen::Matrix3d::Zero();
  Eigen::Vector3d specific_force_mps2(const Eigen::Vector3d& a) const { return K_inv * (a - bias_mps2); }
};

struct ThermalCorrection;  // models/thermal.hpp

class Model {
 public:
  virtual ~Model() = default;
  virtual std::string type() const = 0;
  // Compensated rate (deg/s, table axes) of one raw output vector (deg/s, sensor axes).
  virtual Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const = 0;
  // The same for n samples in columns; out may not alias in. threads: the cores it may use (0:
  // all); the result does not depend on it.
  virtual void rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned threads) const;
  void rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n) const {
    rate_dps_batch(in, out, n, 0);
  }
  // The same for n samples in rows, as C arrays and numpy's (n, 3) arrays hold them (in[3 r + i]:
  // axis i of sample r); out may not alias in. The same bits as rate_dps_batch: by default it goes
  // through rate_dps_batch a block of rows at a time; a model whose kernel reads a row as it lies
  // (linear) overrides it.
  virtual void rate_dps_rows(const double* in, double* out, std::size_t n, unsigned threads) const;
  virtual std::size_t parameter_count() const = 0;
  // Models that know where the gyro does not sense say so: reports_blind() is true, and
  // blind_axes(raw) has bit i set when axis i's rate was reported as 0 because its output lies in
  // the blind zone. compensate writes these as columns blind_x, blind_y, blind_z.
  virtual bool reports_blind() const { return false; }
  virtual unsigned blind_axes(const Eigen::Vector3d& raw_dps) const;
  // rate_dps_batch and blind_axes of every sample at once (blind[r]: the flags of sample r).
  virtual void rate_dps_batch_flagged(
      const double* const in[3], double* const out[3], unsigned* blind, std::size_t n, unsigned threads) const;
  // Models with an accelerometer part (hand-held calibrations) return it: compensate then
  // corrects ax, ay, az as well, and removes the g-sensitivity from gx, gy, gz first.
  virtual const AccelCorrection* accel_correction() const { return nullptr; }
  // Models with a thermal part (models/thermal.hpp) return it: compensation then removes its
  // offset at each sample's temperature before rate_dps, and refuses a log without temperature.
  virtual const ThermalCorrection* thermal_correction() const { return nullptr; }
  // The whole model, with "format" and "type".
  virtual Json to_json() const = 0;
  // A few lines for a person: the parameters and how well they fit.
  virtual std::string summary() const = 0;
};

// The compensated rate of one sample: with the model's g-sensitivity removed first when it has
// one (accel_mps2, the raw accelerometer, must then be given), as compensate does.
Eigen::Vector3d compensated_rate_dps(const Model& model,
                                     const Eigen::Vector3d& raw_dps,
                                     const Eigen::Vector3d* accel_mps2);

// The raw output a model maps to zero rate (its bias for a linear model), by Newton's method on
// the model's own evaluation from 0 with a numerical Jacobian; nothing when it does not converge
// to a rate within 1e-6 deg/s of zero.
std::optional<Eigen::Vector3d> solve_zero_rate_dps(const Model& model);

// Calls visit with each block of a log's rows in order, reading the log again on every call.
using LogReplay = std::function<void(const std::function<void(const RateLog& block)>& visit)>;

// What a model is fitted to: the plateau means, and the log they came from when there is one
// (for models that train on every raw sample inside the plateaus): in memory, or to be read again
// in blocks (the network on raw samples as per-plateau statistics streams it).
struct FitData {
  PlateauTable means;
  const RateLog* log = nullptr;
  LogReplay replay_log;
};

struct ModelType {
  std::string name;
  std::string description;
  // Fits a model; settings are the model's own options (checked by it, unknown keys refused).
  std::function<std::unique_ptr<Model>(const FitData& data, const Json& settings)> fit;
  std::function<std::unique_ptr<Model>(const Json& doc, const std::string& source)> read;
};

const std::vector<ModelType>& model_types();
// For models without options: throws a usage Error when settings is anything but empty.
void require_no_settings(const Json& settings, const std::string& model);
// The registry entry of a model M without options, fitted by fit(means) -> M.
template <class M, class Fit>
ModelType plain_model_type(const std::string& name, const std::string& description, Fit fit) {
  return {name, description,
          [name, fit](const FitData& data, const Json& settings) -> std::unique_ptr<Model> {
            require_no_settings(settings, name);
            return std::make_unique<M>(fit(data.means));
          },
          &M::read};
}
const ModelType& find_model_type(const std::string& name);  // throws a usage Error naming the known ones

// Reads a model, refusing one that cannot compensate (a singular or ill-conditioned K among them).
std::unique_ptr<Model> model_from_json(const Json& doc, const std::string& source);
std::unique_ptr<Model> load_model(const std::string& path);
// Writes the model; a model that model_from_json would refuse is refused before anything is written.
void save_model(const std::string& path, const Model& model);

// The largest condition number (largest over smallest singular value) of a scale-factor matrix K
// that a model accepts: beyond it, inverting K to compensate magnifies an error in the raw output
// a million times or more. It is scale-free: K = 1e-5 I is as good as K = I.
inline constexpr double kMaxConditionNumber = 1e6;
// Throws Error, naming source and what ("K"), when K has a non-finite entry or a condition
// number above kMaxConditionNumber (singular included).
void require_invertible(const Eigen::Matrix3d& K, const std::string& source, const std::string& what);

}  // namespace gyrocal
