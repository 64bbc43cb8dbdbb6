// The source paper's neural-network compensator as a gyrocal model.
//
// raw output (deg/s) -> min-max scaling -> network (tanh hidden layers, linear output) -> inverse
// scaling -> rate (deg/s). Trained on plateau means (the paper's way) or on every raw sample inside
// the plateaus, with the division, initialisation and trainers of nn.hpp. The model file holds
// the layers, weights, both scalings, the settings, the division and the training record.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gyrocal/models/model.hpp"
#include "gyrocal/models/network.hpp"

namespace gyrocal {

namespace internal {
struct FoldedNetwork;
}

// How the samples are divided into training, validation and test subsets.
enum class Division {
  random,   // each sample on its own ("random")
  plateau,  // whole plateaus ("plateau"): a held-out plateau is one the network never saw
};
// What the network is trained on.
enum class TrainingSamples {
  means,  // one sample per plateau, its means ("means"; the paper's way)
  raw,    // every sample inside the plateaus ("raw"; needs the log)
};
// How raw samples enter the training.
enum class RawLoss {
  // Each plateau's samples of each subset as their count, mean and covariance (summarise_groups
  // in network.hpp): the per-sample error to the third order of the noise, at the cost of
  // training on 6 points per plateau ("statistics").
  statistics,
  exact,  // every sample in every epoch ("exact")
};
std::string to_string(Division d);
std::string to_string(TrainingSamples s);
std::string to_string(RawLoss l);

struct NnSettings {
  std::vector<int> hidden = {5};
  TrainOptions train;
  std::uint64_t seed = 1;
  int restarts = 1;  // networks trained from seeds seed, seed+1, ...; the best validation wins
  Division divide = Division::random;
  TrainingSamples samples = TrainingSamples::means;
  RawLoss raw_loss = RawLoss::statistics;
  std::size_t decimate = 1;  // raw samples: every n-th
  double train_ratio = 0.70, val_ratio = 0.15, test_ratio = 0.15;

  // Throws a usage Error naming the first setting out of its range.
  void validate() const;
  // Reads the settings of nn_setting_specs(); unknown keys and bad values: a usage Error.
  static NnSettings from_json(const Json& settings);
  Json to_json() const;  // every saved setting
};

// One setting of the network, in the one table that fit's flags, NnSettings::from_json and
// NnSettings::to_json all read: its JSON key (the flag is --key with '-' for '_'), what it means,
// the kind of value it takes, and where it lives in NnSettings. The default shown in the help
// comes from NnSettings{}.
struct NnSettingSpec {
  enum class Kind { real, integer, text, sizes };
  std::string key;
  std::string help;
  Kind kind = Kind::real;
  bool saved = true;            // written to the model file (not threads: it never changes a result)
  bool on_command_line = true;  // a flag of gyrocal fit
  std::function<Json(const NnSettings&)> get;
  std::function<void(NnSettings&, const Json&)> set;  // the value is of the setting's kind

  std::string flag() const;          // "--min-grad"
  std::string default_text() const;  // "1e-07", "5", "random"
};
const std::vector<NnSettingSpec>& nn_setting_specs();

class NnModel final : public Model {
 public:
  NnModel(Network net, MinMaxScaling input, MinMaxScaling target);

  static constexpr const char* kType = "nn";  // its name in files and flags
  std::string type() const override { return kType; }
  Eigen::Vector3d rate_dps(const Eigen::Vector3d& raw_dps) const override;
  using Model::rate_dps_batch;
  void rate_dps_batch(const double* const in[3], double* const out[3], std::size_t n, unsigned threads) const override;
  std::size_t parameter_count() const override { return net_.parameter_count(); }
  Json to_json() const override;
  std::string summary() const override;

  const Network& network() const { return net_; }
  const MinMaxScaling& input_scaling() const { return input_; }
  const MinMaxScaling& target_scaling() const { return target_; }
  static std::unique_ptr<Model> read(const Json& doc, const std::string& source);

  // What training produced (empty for a model read without a record).
  NnSettings settings;
  TrainSummary training;
  std::vector<double> restart_best_val_mse;
  std::size_t train_count = 0, val_count = 0, test_count = 0;

 private:
  Network net_;
  MinMaxScaling input_, target_;
  // With one hidden layer: the network and its scalings folded into the vector kernel's form
  // (src/models/vector_kernels.hpp), which rate_dps and rate_dps_batch both evaluate.
  std::shared_ptr<const internal::FoldedNetwork> folded_;
};

// Samples in deg/s, one per column: raw (3 x m), their targets (3 x m) and subsets.
using SampleVisitor = std::function<void(
    const Eigen::MatrixXd& raw_dps, const Eigen::MatrixXd& true_dps, const std::vector<int>& subset)>;

// The samples a network was trained on, in deg/s, and their subsets (for the regression plot).
struct NnFit {
  std::unique_ptr<NnModel> model;
  Eigen::MatrixXd raw_dps;   // 3 x N; empty when the samples were streamed from the log
  Eigen::MatrixXd true_dps;  // 3 x N
  std::vector<int> subset;   // 0 train, 1 validation, 2 test
  // What the network was trained on, in unit scaling: the same samples, or with raw samples and
  // RawLoss::statistics their groups' weighted points.
  TrainingData scaled;
  // A streamed fit's samples, read from the log again (for_each_sample_block calls it).
  std::function<void(const SampleVisitor&)> replay;
};

// Every sample of a fit, in blocks: raw_dps, true_dps and subset at once, or a streamed fit's
// block by block from its log.
void for_each_sample_block(const NnFit& fit, const SampleVisitor& visit);

NnFit fit_nn(const FitData& data, const NnSettings& settings);

ModelType nn_model_type();

}  // namespace gyrocal
