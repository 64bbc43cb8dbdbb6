// A small feed-forward network and its trainers, as the source paper used them.
//
// The network maps inputs scaled to [-1, 1] to targets scaled to [-1, 1]: tanh hidden layers and
// a linear output layer (the paper's 3-5-3 by default). Training follows the paper's tool (a
// MATLAB-style fitting network): min-max scaling from the training data, Nguyen-Widrow
// initialisation (D. Nguyen, B. Widrow, "Improving the learning speed of 2-layer neural networks
// by choosing initial values of the adaptive weights", IJCNN 1990), a random 70/15/15 division,
// and Levenberg-Marquardt with early stopping: mu starts at 0.001, is multiplied by 0.1 after a
// step that lowers the training error and by 10 after one that does not, up to 1e10; training
// stops at the goal, at a gradient below 1e-7, after 6 epochs without a better validation error
// (returning the weights of the best validation epoch) or after 1000 epochs. Plain gradient
// descent and gradient descent with momentum and an adaptive learning rate are the classic
// alternatives.
//
// The Jacobian of the outputs with respect to the weights is analytic. J^T J and J^T e are
// accumulated over fixed chunks of samples on all cores and summed in chunk order, so the result
// does not depend on the thread count, and J is never stored whole.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/json_fwd.hpp"

namespace gyrocal {

// Bounds on what a flag or a model file may ask for, checked before anything is allocated: units
// per layer, hidden layers, and epochs (each epoch is recorded in the model for its plot).
inline constexpr int kMaxLayerUnits = 1000;
inline constexpr std::size_t kMaxHiddenLayers = 8;
inline constexpr int kMaxEpochs = 100000;

// x_unit = 2 (x - min) / (max - min) - 1 per component; a component with no range maps to 0.
struct MinMaxScaling {
  Eigen::VectorXd min, max;
  static MinMaxScaling fit(const Eigen::MatrixXd& columns_are_samples);
  Eigen::VectorXd to_unit(const Eigen::VectorXd& x) const;
  Eigen::VectorXd from_unit(const Eigen::VectorXd& u) const;
  Json to_json() const;
  static MinMaxScaling from_json(const JsonObject& o, std::size_t size);
};

class Network {
 public:
  Network() = default;
  explicit Network(std::vector<int> sizes);  // {inputs, hidden..., outputs}

  const std::vector<int>& sizes() const { return sizes_; }
  std::size_t parameter_count() const { return static_cast<std::size_t>(theta_.size()); }
  const Eigen::VectorXd& parameters() const { return theta_; }
  // Where layer l's weights start in parameters(): W (sizes[l+1] x sizes[l], row-major), then biases.
  const std::vector<std::size_t>& offsets() const { return offsets_; }
  void set_parameters(const Eigen::VectorXd& theta);

  // Nguyen-Widrow initialisation of the hidden layers, small uniform output weights.
  void initialise(std::uint64_t seed);

  // Output for one input (both in unit scaling).
  Eigen::VectorXd forward(const Eigen::VectorXd& x) const;
  // Outputs for the columns of X.
  Eigen::MatrixXd forward_batch(const Eigen::Ref<const Eigen::MatrixXd>& X) const;
  // Output y and its Jacobian J (outputs x parameters) at x.
  void jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& y, Eigen::MatrixXd& J) const;

  Json to_json() const;
  static Network from_json(const Json& layers, const std::string& source);

 private:
  std::vector<int> sizes_;
  std::vector<std::size_t> offsets_;
  Eigen::VectorXd theta_;
};

enum class Trainer { lm, gd, gdx };
inline constexpr EnumTable<Trainer, 3> kTrainers{"trainer",
                                                 {{{Trainer::lm, "lm"}, {Trainer::gd, "gd"}, {Trainer::gdx, "gdx"}}}};
Trainer parse_trainer(const std::string& name);
std::string to_string(Trainer t);

struct TrainOptions {
  Trainer trainer = Trainer::lm;
  int max_epochs = 1000;       // at most kMaxEpochs
  double goal_mse = 0.0;       // stop when the training MSE (unit scaling) reaches it
  double min_gradient = 1e-7;  // stop when the gradient norm falls below it
  int max_fail = 6;            // validation checks: epochs without improvement before stopping
  // Levenberg-Marquardt
  double mu = 0.001, mu_dec = 0.1, mu_inc = 10.0, mu_max = 1e10;
  // gradient descent (gd, gdx)
  double learning_rate = 0.01;
  double lr_inc = 1.05, lr_dec = 0.7, momentum = 0.9, max_perf_inc = 1.04;  // gdx
  unsigned threads = 0;   // 0: all hardware threads (the result does not depend on it)
  void validate() const;  // throws a usage Error for a setting out of range
};

struct EpochRecord {
  int epoch = 0;
  double train_mse = 0, val_mse = 0, test_mse = 0;  // in unit (scaled) target space
  double mu = 0;                                    // LM damping, or the learning rate for gd/gdx
  double gradient = 0;                              // norm of the gradient of the training SSE
};

// Why training stopped, each with its condition (the first one met ends the loop).
enum class StopReason {
  max_epochs,    // epoch == max_epochs
  goal_met,      // training MSE <= goal_mse
  min_gradient,  // |J^T e| < min_gradient
  mu_max,        // LM: mu > mu_max after a failed step
  validation,    // the validation MSE has not improved for max_fail epochs
};

struct TrainSummary {
  std::vector<EpochRecord> epochs;
  int best_epoch = 0;
  StopReason stop_reason = StopReason::max_epochs;
  int max_fail = 6;         // the validation stop's count, for its text
  double best_val_mse = 0;  // the training MSE where there is no validation subset
  // "maximum epochs reached", ..., "validation error did not improve for 6 epochs" (as in the file)
  std::string stop_text() const;
  Json to_json() const;
  static TrainSummary from_json(const JsonObject& o);
};

// Samples in unit scaling, one per column, and their subset: 0 train, 1 validation, 2 test.
// A sample may carry a weight: it counts as that many samples in every sum (empty: 1 each).
struct TrainingData {
  Eigen::MatrixXd inputs;   // n_in x N
  Eigen::MatrixXd targets;  // n_out x N
  std::vector<int> subset;
  std::vector<double> weight;  // N weights > 0, or empty
  std::size_t count(int s) const;
};

// Samples that share a target, summarised by their sufficient statistics. Each group (the samples
// of one `group` label and one subset, all with the same target) becomes 2 n_in weighted points,
// m +- sqrt(n_in) sqrt(lambda_j) v_j, each of weight count / (2 n_in), from the group's count, mean
// m and covariance (eigenpairs lambda_j, v_j; divided by the count). These points have the
// group's count, mean and covariance exactly and no third central moment, so every sum over
// them of a smooth function of the input, such as the squared error or its gradient with respect
// to the weights, equals the sum over the group's samples up to the third-order term of its
// Taylor series: with M3 the largest third directional derivative of that function within the
// group's spread, the two differ by at most M3 / 6 times (sum |x - m|^3 over the samples + the same
// over the points). The second-order term is training with input noise, that is Tikhonov
// regularisation (C. M. Bishop, "Training with noise is equivalent to Tikhonov regularization",
// Neural Computation 7(1), 1995). Groups are in the order of their first sample.
TrainingData summarise_groups(const TrainingData& samples, const std::vector<std::size_t>& group);

// One group's sufficient statistics, in unit scaling: its total weight, mean, the lower triangle
// of sum w (x - mean)(x - mean)^T, its target and subset.
struct GroupStatistics {
  double total = 0;
  Eigen::VectorXd mean;
  Eigen::MatrixXd scatter;
  Eigen::VectorXd target;
  int subset = 0;
};
// The 2 n_in weighted points of each group, as summarise_groups makes them (the groups in order).
TrainingData group_points(const std::vector<GroupStatistics>& groups);

// Trains net in place, starting from its current weights; returns the weights of the best
// validation epoch in net.
TrainSummary train(Network& net, const TrainingData& data, const TrainOptions& options);

// J^T J (full, symmetric), J^T e and the SSE over one subset (-1: all), unit scaling,
// e = output - target. structured: the one-hidden-layer shortcut where it applies (the result is
// the same up to rounding); otherwise row-by-row rank updates.
struct NormalEquations {
  Eigen::MatrixXd JtJ;
  Eigen::VectorXd Jte;
  double sse = 0;
};
NormalEquations normal_equations(const Network& net, const TrainingData& data, int subset, bool structured = true);

// Mean squared error of the network on one subset (-1: all samples), unit scaling.
double subset_mse(const Network& net, const TrainingData& data, int subset);

}  // namespace gyrocal
