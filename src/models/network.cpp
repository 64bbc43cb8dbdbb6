#include "gyrocal/models/network.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/random.hpp"

#include "network_internal.hpp"

namespace gyrocal {

using namespace internal;  // the passes shared with train.cpp

// ---------------------------------------------------------------- scaling

MinMaxScaling MinMaxScaling::fit(const Eigen::MatrixXd& X) {
  MinMaxScaling s;
  s.min = X.rowwise().minCoeff();
  s.max = X.rowwise().maxCoeff();
  return s;
}

Eigen::VectorXd MinMaxScaling::to_unit(const Eigen::VectorXd& x) const {
  Eigen::VectorXd u(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double range = max[i] - min[i];
    u[i] = range > 0 ? 2.0 * (x[i] - min[i]) / range - 1.0 : 0.0;
  }
  return u;
}

Eigen::VectorXd MinMaxScaling::from_unit(const Eigen::VectorXd& u) const {
  Eigen::VectorXd x(u.size());
  for (Eigen::Index i = 0; i < u.size(); ++i) x[i] = min[i] + (u[i] + 1.0) * 0.5 * (max[i] - min[i]);
  return x;
}

Json MinMaxScaling::to_json() const {
  return {{"min", std::vector<double>(min.data(), min.data() + min.size())},
          {"max", std::vector<double>(max.data(), max.data() + max.size())}};
}

MinMaxScaling MinMaxScaling::from_json(const JsonObject& o, std::size_t size) {
  MinMaxScaling s;
  s.min.resize(static_cast<Eigen::Index>(size));
  s.max.resize(static_cast<Eigen::Index>(size));
  const std::vector<double> min = o.numbers("min", size), max = o.numbers("max", size);
  for (std::size_t i = 0; i < size; ++i) {
    s.min[static_cast<Eigen::Index>(i)] = min[i];
    s.max[static_cast<Eigen::Index>(i)] = max[i];
  }
  if ((s.max.array() < s.min.array()).any()) o.fail("max", "max >= min in every component");
  return s;
}

// ---------------------------------------------------------------- network

Network::Network(std::vector<int> sizes) : sizes_(std::move(sizes)) {
  if (sizes_.size() < 2) throw_usage("a network needs an input and an output layer");
  for (int s : sizes_)
    if (s < 1) throw_usage("every layer needs at least 1 neuron (a hidden layer of 0 units was asked for)");
  std::size_t total = 0;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    offsets_.push_back(total);
    total += static_cast<std::size_t>(sizes_[l + 1]) * static_cast<std::size_t>(sizes_[l] + 1);
  }
  theta_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(total));
}

void Network::set_parameters(const Eigen::VectorXd& theta) {
  if (theta.size() != theta_.size()) throw Error("network parameter vector has the wrong size");
  theta_ = theta;
}

void Network::initialise(std::uint64_t seed) {
  Rng rng(seed, Stream::nn_init);
  auto uniform = [&](double a) { return a * (2.0 * rng.uniform() - 1.0); };
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    const int n_in = sizes_[l], n_out = sizes_[l + 1];
    double* W = theta_.data() + offsets_[l];
    double* b = W + static_cast<std::size_t>(n_out * n_in);
    const bool hidden = l + 2 < sizes_.size();
    if (hidden) {
      // Nguyen-Widrow: each neuron's weight vector of norm beta = 0.7 H^(1/n), biases in +-beta,
      // so that the neurons' active regions tile the [-1, 1] input range.
      const double beta = 0.7 * std::pow(static_cast<double>(n_out), 1.0 / n_in);
      for (int i = 0; i < n_out; ++i) {
        double norm = 0;
        for (int j = 0; j < n_in; ++j) {
          W[i * n_in + j] = uniform(1.0);
          norm += W[i * n_in + j] * W[i * n_in + j];
        }
        norm = std::sqrt(norm);
        for (int j = 0; j < n_in; ++j) W[i * n_in + j] *= beta / (norm > 0 ? norm : 1.0);
        b[i] = uniform(beta);
      }
    } else {
      const double a = 1.0 / std::sqrt(static_cast<double>(n_in));
      for (int k = 0; k < n_out * n_in; ++k) W[k] = uniform(a);
      for (int i = 0; i < n_out; ++i) b[i] = uniform(a);
    }
  }
}

Eigen::VectorXd Network::forward(const Eigen::VectorXd& x) const { return forward_batch(x); }

Eigen::MatrixXd Network::forward_batch(const Eigen::Ref<const Eigen::MatrixXd>& X) const {
  Eigen::MatrixXd A = X;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    const int n_in = sizes_[l], n_out = sizes_[l + 1];
    const Eigen::Map<const RowMajor> W(theta_.data() + offsets_[l], n_out, n_in);
    const Eigen::Map<const Eigen::VectorXd> b(theta_.data() + offsets_[l] + n_out * n_in, n_out);
    Eigen::MatrixXd Z = (W * A).colwise() + b;
    if (l + 2 < sizes_.size()) activate(Z.data(), static_cast<std::size_t>(Z.size()));
    A = std::move(Z);
  }
  return A;
}

void Network::jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& y, Eigen::MatrixXd& J) const {
  Workspace w(sizes_);
  y.resize(sizes_.back());
  J.resize(sizes_.back(), theta_.size());
  jacobian_at(sizes_, offsets_, theta_.data(), x.data(), w, y.data(), J.block(0, 0, J.rows(), J.cols()));
}

Json Network::to_json() const {
  Json layers = Json::array();
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    const int n_in = sizes_[l], n_out = sizes_[l + 1];
    Json W = Json::array();
    for (int i = 0; i < n_out; ++i) {
      Json row = Json::array();
      for (int j = 0; j < n_in; ++j) row.push_back(theta_[static_cast<Eigen::Index>(offsets_[l] + i * n_in + j)]);
      W.push_back(row);
    }
    Json b = Json::array();
    for (int i = 0; i < n_out; ++i) b.push_back(theta_[static_cast<Eigen::Index>(offsets_[l] + n_out * n_in + i)]);
    layers.push_back({{"inputs", n_in},
                      {"outputs", n_out},
                      {"activation", l + 2 < sizes_.size() ? "tanh" : "linear"},
                      {"weights", W},
                      {"biases", b}});
  }
  return layers;
}

Network Network::from_json(const Json& layers, const std::string& source) {
  if (!layers.is_array() || layers.empty()) throw_at(source, 0, "layers: expected a non-empty array");
  std::vector<int> sizes;
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const JsonObject o(layers[l], source, "layers[" + std::to_string(l) + "]");
    // Sizes are checked against the weights the file holds before anything is allocated.
    const int n_in = static_cast<int>(o.integer_in("inputs", 1, kMaxLayerUnits));
    const int n_out = static_cast<int>(o.integer_in("outputs", 1, kMaxLayerUnits));
    const Json& weights = o.array("weights");
    if (weights.size() != static_cast<std::size_t>(n_out) ||
        !std::all_of(weights.begin(), weights.end(),
                     [&](const Json& row) { return row.is_array() && row.size() == static_cast<std::size_t>(n_in); }))
      o.fail("weights", fmt::format("{} rows of {} numbers (outputs x inputs)", n_out, n_in));
    if (l == 0)
      sizes.push_back(n_in);
    else if (n_in != sizes.back())
      o.fail("inputs", fmt::format("{} (the previous layer's outputs)", sizes.back()));
    sizes.push_back(n_out);
    const std::string act = o.string("activation");
    if (act != (l + 1 < layers.size() ? "tanh" : "linear"))
      o.fail("activation", l + 1 < layers.size() ? "\"tanh\" (hidden layer)" : "\"linear\" (output layer)");
  }
  Network net(sizes);
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const JsonObject o(layers[l], source, "layers[" + std::to_string(l) + "]");
    const int n_in = sizes[l], n_out = sizes[l + 1];
    const Eigen::MatrixXd W = o.matrix("weights", n_out, n_in);
    const std::vector<double> b = o.numbers("biases", static_cast<std::size_t>(n_out));
    for (int i = 0; i < n_out; ++i) {
      for (int j = 0; j < n_in; ++j) net.theta_[static_cast<Eigen::Index>(net.offsets_[l] + i * n_in + j)] = W(i, j);
      net.theta_[static_cast<Eigen::Index>(net.offsets_[l] + n_out * n_in + i)] = b[static_cast<std::size_t>(i)];
    }
  }
  return net;
}

}  // namespace gyrocal
