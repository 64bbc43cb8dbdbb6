// The source paper's neural-network compensator as a gyrocal model.
//
// raw output (deg/s) -> min-max scaling -> network (tanh hidden layers, linear output) -> inverse
// scaling -> rate (deg/s). Trained on plateau means (the paper's way) or on every raw sample inside
// the plateaus, with the division, initialisation and trainers of nn.hpp. The model file holds
// the layers, weights, both scalings, the settings, the division and the training record.
#pragma once

#include <memory>

#include "gyrocal/models/model.hpp"
#include "gyrocal/models/network.hpp"

namespace gyrocal {

struct NnSettings {
  std::vector<int> hidden = {5};
  TrainOptions train;
  std::uint64_t seed = 1;
  int restarts = 1;                  // networks trained from seeds seed, seed+1, ...; the best validation wins
  std::string divide = "random";     // "random" samples, or whole "plateau"s
  std::string samples = "means";     // "means" or "raw"
  std::size_t decimate = 1;          // raw samples: every n-th
  double train_ratio = 0.70, val_ratio = 0.15, test_ratio = 0.15;

  static NnSettings from_json(const Json& settings);  // unknown keys and bad values: a usage Error
  Json to_json() const;
};

class NnModel final : public Model {
 public:
  NnModel(Network net, MinMaxScaling input, MinMaxScaling target);

  std::string type() const override { return "nn"; }
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  void rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n) const override;
  std::size_t parameter_count() const override { return net_.parameter_count(); }
  Json to_json() const override;
  std::string summary() const override;

  const Network& network() const { return net_; }
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

  // What training produced (empty for a model read without a record).
  NnSettings settings;
  TrainSummary training;
  std::vector<double> restart_best_val_mse;
  std::size_t train_count = 0, val_count = 0, test_count = 0;

 private:
  Network net_;
  MinMaxScaling input_, target_;
};

// The samples a network was trained on, in deg/s, and their subsets (for the regression plot).
struct NnFit {
  std::unique_ptr<NnModel> model;
  Eigen::MatrixXd raw_dps;   // 3 x N
  Eigen::MatrixXd true_dps;  // 3 x N
  std::vector<int> subset;   // 0 train, 1 validation, 2 test
  TrainingData scaled;       // the same samples in unit scaling, as the network was trained on them
};

NnFit fit_nn(const FitData& data, const NnSettings& settings);

ModelType nn_model_type();

}  // namespace gyrocal
