#include "gyrocal/models/network.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/core/random.hpp"

namespace gyrocal {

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
  for (const char* key : {"min", "max"}) {
    const Json& v = o.array(key);
    if (v.size() != size) o.fail(key, fmt::format("an array of {} numbers", size));
    for (std::size_t i = 0; i < size; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) o.fail(key, "finite numbers");
      (std::string(key) == "min" ? s.min : s.max)[static_cast<Eigen::Index>(i)] = v[i].get<double>();
    }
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

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// tanh through one exp: 1 - 2 / (1 + e^(2z)), about three times faster than std::tanh here and
// within 1e-16 of it absolutely (the network needs no more). Every pass uses this one function,
// so outputs, Jacobians and errors agree exactly.
inline double activation(double z) { return 1.0 - 2.0 / (1.0 + std::exp(2.0 * z)); }

// Per-thread scratch for forward and backward passes: no allocation per sample.
struct Workspace {
  std::vector<Eigen::VectorXd> a;  // activations, a[0] = input
  std::vector<Eigen::MatrixXd> D;  // dy/dz of each layer's pre-activation: n_out x n_layer
  Eigen::MatrixXd tmp;
  explicit Workspace(const std::vector<int>& sizes) {
    for (int s : sizes) a.emplace_back(s);
    for (int s : sizes) D.emplace_back(sizes.back(), s);
  }
};

}  // namespace

Eigen::VectorXd Network::forward(const Eigen::VectorXd& x) const { return forward_batch(x); }

Eigen::MatrixXd Network::forward_batch(const Eigen::MatrixXd& X) const {
  Eigen::MatrixXd A = X;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    const int n_in = sizes_[l], n_out = sizes_[l + 1];
    const Eigen::Map<const RowMajor> W(theta_.data() + offsets_[l], n_out, n_in);
    const Eigen::Map<const Eigen::VectorXd> b(theta_.data() + offsets_[l] + n_out * n_in, n_out);
    Eigen::MatrixXd Z = (W * A).colwise() + b;
    if (l + 2 < sizes_.size()) Z = Z.unaryExpr(&activation);
    A = std::move(Z);
  }
  return A;
}

namespace {

// y and J (n_out x P) at one input; J is written through the given block.
template <typename Block>
void jacobian_at(const std::vector<int>& sizes,
                 const std::vector<std::size_t>& offsets,
                 const double* theta,
                 const double* x,
                 Workspace& w,
                 double* y,
                 Block J) {
  const std::size_t layers = sizes.size() - 1;
  for (int i = 0; i < sizes[0]; ++i) w.a[0][i] = x[i];
  for (std::size_t l = 0; l < layers; ++l) {
    const int n_in = sizes[l], n_out = sizes[l + 1];
    const Eigen::Map<const RowMajor> W(theta + offsets[l], n_out, n_in);
    const Eigen::Map<const Eigen::VectorXd> b(theta + offsets[l] + n_out * n_in, n_out);
    w.a[l + 1].noalias() = W * w.a[l];
    w.a[l + 1] += b;
    if (l + 1 < layers) w.a[l + 1] = w.a[l + 1].unaryExpr(&activation);
  }
  const int n_y = sizes.back();
  for (int k = 0; k < n_y; ++k) y[k] = w.a[layers][k];
  // Backward: D[layers] = I (linear output); D[l] = (D[l+1] W_l) .* (1 - a_l^2) for hidden l.
  w.D[layers].setIdentity();
  for (std::size_t l = layers; l-- > 0;) {
    const int n_in = sizes[l], n_out = sizes[l + 1];
    const std::size_t off = offsets[l];
    const Eigen::MatrixXd& Dn = w.D[l + 1];
    for (int i = 0; i < n_out; ++i) {
      for (int j = 0; j < n_in; ++j) J.col(static_cast<Eigen::Index>(off + i * n_in + j)) = Dn.col(i) * w.a[l][j];
      J.col(static_cast<Eigen::Index>(off + n_out * n_in + i)) = Dn.col(i);
    }
    if (l > 0) {
      const Eigen::Map<const RowMajor> W(theta + off, n_out, n_in);
      w.D[l].noalias() = Dn * W;
      for (int j = 0; j < n_in; ++j) w.D[l].col(j) *= 1.0 - w.a[l][j] * w.a[l][j];
    }
  }
}

}  // namespace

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
    const int n_in = o.integer("inputs"), n_out = o.integer("outputs");
    if (n_in < 1 || n_out < 1) o.fail("inputs", "layer sizes >= 1");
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
    const Json& W = o.array("weights");
    const Json& b = o.array("biases");
    if (W.size() != static_cast<std::size_t>(n_out))
      o.fail("weights", fmt::format("{} rows of {} numbers", n_out, n_in));
    if (b.size() != static_cast<std::size_t>(n_out)) o.fail("biases", fmt::format("{} numbers", n_out));
    for (int i = 0; i < n_out; ++i) {
      const Json& row = W[static_cast<std::size_t>(i)];
      if (!row.is_array() || row.size() != static_cast<std::size_t>(n_in))
        o.fail("weights", fmt::format("{} rows of {} numbers", n_out, n_in));
      for (int j = 0; j < n_in; ++j) {
        const Json& v = row[static_cast<std::size_t>(j)];
        if (!v.is_number() || !std::isfinite(v.get<double>())) o.fail("weights", "finite numbers");
        net.theta_[static_cast<Eigen::Index>(net.offsets_[l] + i * n_in + j)] = v.get<double>();
      }
      const Json& v = b[static_cast<std::size_t>(i)];
      if (!v.is_number() || !std::isfinite(v.get<double>())) o.fail("biases", "finite numbers");
      net.theta_[static_cast<Eigen::Index>(net.offsets_[l] + n_out * n_in + i)] = v.get<double>();
    }
  }
  return net;
}

// ---------------------------------------------------------------- training

namespace {

constexpr EnumTable<Trainer, 3> kTrainers{"trainer",
                                          {{{Trainer::lm, "lm"}, {Trainer::gd, "gd"}, {Trainer::gdx, "gdx"}}}};

}  // namespace

Trainer parse_trainer(const std::string& name) { return kTrainers.parse(name); }

std::string to_string(Trainer t) { return std::string(kTrainers.name(t)); }

void TrainOptions::validate() const {
  if (max_epochs < 0) throw_usage("--epochs must be >= 0");
  if (!(goal_mse >= 0)) throw_usage("--goal must be >= 0");
  if (!(min_gradient >= 0)) throw_usage("--min-grad must be >= 0");
  if (max_fail < 1) throw_usage("--max-fail must be >= 1");
  if (!(mu > 0) || !(mu_dec > 0 && mu_dec < 1) || !(mu_inc > 1) || !(mu_max >= mu))
    throw_usage("Levenberg-Marquardt needs mu > 0, 0 < mu_dec < 1, mu_inc > 1 and mu_max >= mu");
  if (!(learning_rate > 0)) throw_usage("--lr must be > 0");
  if (!(momentum >= 0 && momentum < 1)) throw_usage("--momentum must be in [0, 1)");
  if (!(lr_inc > 1) || !(lr_dec > 0 && lr_dec < 1) || !(max_perf_inc >= 1))
    throw_usage("gdx needs lr_inc > 1, 0 < lr_dec < 1 and max_perf_inc >= 1");
}

Json TrainSummary::to_json() const {
  Json e = Json::array();
  for (const EpochRecord& r : epochs)
    e.push_back({{"epoch", r.epoch},
                 {"train_mse", r.train_mse},
                 {"val_mse", r.val_mse},
                 {"test_mse", r.test_mse},
                 {"mu", r.mu},
                 {"gradient", r.gradient}});
  return {{"best_epoch", best_epoch}, {"best_val_mse", best_val_mse}, {"stop_reason", stop_text()}, {"epochs", e}};
}

namespace {

constexpr EnumTable<StopReason, 4> kStopReasons{"stop reason",
                                                {{{StopReason::max_epochs, "maximum epochs reached"},
                                                  {StopReason::goal_met, "performance goal met"},
                                                  {StopReason::min_gradient, "gradient below the minimum"},
                                                  {StopReason::mu_max, "mu reached its maximum"}}}};
constexpr std::string_view kValidationStop[2] = {"validation error did not improve for ", " epochs"};

}  // namespace

std::string TrainSummary::stop_text() const {
  if (stop_reason == StopReason::validation)
    return fmt::format("{}{}{}", kValidationStop[0], max_fail, kValidationStop[1]);
  return std::string(kStopReasons.name(stop_reason));
}

TrainSummary TrainSummary::from_json(const JsonObject& o) {
  TrainSummary s;
  s.best_epoch = o.integer("best_epoch");
  s.best_val_mse = o.number("best_val_mse");
  const std::string stop = o.string("stop_reason");
  if (const auto r = kStopReasons.find(stop)) {
    s.stop_reason = *r;
  } else {
    const std::string_view text(stop);
    int count = 0;
    const bool validation = text.starts_with(kValidationStop[0]) && text.ends_with(kValidationStop[1]) &&
                            std::from_chars(text.data() + kValidationStop[0].size(),
                                            text.data() + text.size() - kValidationStop[1].size(), count)
                                    .ptr == text.data() + text.size() - kValidationStop[1].size();
    if (!validation)
      o.fail("stop_reason", kStopReasons.expected() + " or \"validation error did not improve for N epochs\"");
    s.stop_reason = StopReason::validation;
    s.max_fail = count;
  }
  const Json& e = o.array("epochs");
  for (std::size_t k = 0; k < e.size(); ++k) {
    const JsonObject r(e[k], o.source(), o.where("epochs") + "[" + std::to_string(k) + "]");
    s.epochs.push_back({r.integer("epoch"), r.number("train_mse"), r.number("val_mse"), r.number("test_mse"),
                        r.number("mu"), r.number("gradient")});
  }
  return s;
}

std::size_t TrainingData::count(int s) const {
  return static_cast<std::size_t>(std::count(subset.begin(), subset.end(), s));
}

namespace {

constexpr std::size_t kChunk = 2048;  // samples per accumulation chunk (fixed: results do not depend on threads)

struct Normal {
  Eigen::MatrixXd JtJ;  // lower triangle filled
  Eigen::VectorXd Jte;
  double sse = 0;
  std::size_t values = 0;
};

// The same sums for a network with one hidden layer, from the structure of its Jacobian: the row
// of output k is [D_k (x) [x;1] | 0 .. [a;1] (in block k) .. 0] with D_k = W2(k,:) .* (1 - a^2),
// so J^T J is assembled from products of chunk-wide matrices (hidden-hidden, hidden-output,
// output-output blocks) instead of rank updates with mostly-zero rows.
Normal accumulate_one_hidden(const Network& net,
                             const TrainingData& d,
                             const std::vector<std::size_t>& index,
                             unsigned threads) {
  const int I = net.sizes()[0], H = net.sizes()[1], O = net.sizes()[2];
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());
  const Eigen::Index nh = H * (I + 1), no = H + 1;
  const double* theta = net.parameters().data();
  const Eigen::Map<const RowMajor> W1(theta, H, I);
  const Eigen::Map<const Eigen::VectorXd> b1(theta + H * I, H);
  const Eigen::Map<const RowMajor> W2(theta + nh, O, H);
  const Eigen::Map<const Eigen::VectorXd> b2(theta + nh + O * H, O);
  // Parameter index of hidden (i, j) (j == I: the bias) and of output (k, m) (m == H: the bias).
  auto hidden_index = [&](Eigen::Index c) {
    const Eigen::Index i = c / (I + 1), j = c % (I + 1);
    return j < I ? i * I + j : H * I + i;
  };
  auto output_index = [&](int k, Eigen::Index m) { return m < H ? nh + k * H + m : nh + O * H + k; };
  struct Sums {
    Eigen::MatrixXd hh, oo;
    std::vector<Eigen::MatrixXd> ho;
    Eigen::VectorXd gh;
    std::vector<Eigen::VectorXd> go;
    double sse = 0;
    std::size_t values = 0;
  };
  const std::size_t chunks = (index.size() + kChunk - 1) / kChunk;
  std::vector<Sums> part(chunks);
  parallel_for(chunks, threads, [&](std::size_t c) {
    const std::size_t first = c * kChunk, last = std::min(index.size(), first + kChunk);
    const Eigen::Index M = static_cast<Eigen::Index>(last - first);
    Eigen::MatrixXd X(I + 1, M), T(O, M);
    for (Eigen::Index s = 0; s < M; ++s) {
      const Eigen::Index i = static_cast<Eigen::Index>(index[first + static_cast<std::size_t>(s)]);
      X.col(s).head(I) = d.inputs.col(i);
      X(I, s) = 1.0;
      T.col(s) = d.targets.col(i);
    }
    Eigen::MatrixXd A(H + 1, M);
    A.topRows(H) = ((W1 * X.topRows(I)).colwise() + b1).unaryExpr(&activation);
    A.row(H).setOnes();
    const Eigen::MatrixXd E = ((W2 * A.topRows(H)).colwise() + b2) - T;
    const Eigen::ArrayXXd S = 1.0 - A.topRows(H).array().square();
    Sums& r = part[c];
    r.hh = Eigen::MatrixXd::Zero(nh, nh);
    r.gh = Eigen::VectorXd::Zero(nh);
    Eigen::MatrixXd Jh(M, nh);
    for (int k = 0; k < O; ++k) {
      const Eigen::ArrayXXd Dk = S.colwise() * W2.row(k).transpose().array();  // H x M
      for (Eigen::Index i = 0; i < H; ++i)
        for (Eigen::Index j = 0; j <= I; ++j)
          Jh.col(i * (I + 1) + j) = (Dk.row(i) * X.row(j).array()).transpose().matrix();
      r.hh.selfadjointView<Eigen::Lower>().rankUpdate(Jh.transpose());
      r.ho.push_back(Jh.transpose() * A.transpose());
      r.gh.noalias() += Jh.transpose() * E.row(k).transpose();
      r.go.push_back(A * E.row(k).transpose());
    }
    r.oo = A * A.transpose();
    r.sse = E.squaredNorm();
    r.values = static_cast<std::size_t>(M * O);
  });
  Normal total;
  total.JtJ = Eigen::MatrixXd::Zero(P, P);
  total.Jte = Eigen::VectorXd::Zero(P);
  Eigen::MatrixXd hh = Eigen::MatrixXd::Zero(nh, nh), oo = Eigen::MatrixXd::Zero(no, no);
  std::vector<Eigen::MatrixXd> ho(static_cast<std::size_t>(O), Eigen::MatrixXd::Zero(nh, no));
  Eigen::VectorXd gh = Eigen::VectorXd::Zero(nh);
  std::vector<Eigen::VectorXd> go(static_cast<std::size_t>(O), Eigen::VectorXd::Zero(no));
  for (const Sums& r : part) {
    hh += r.hh;
    oo += r.oo;
    gh += r.gh;
    for (std::size_t k = 0; k < static_cast<std::size_t>(O); ++k) {
      ho[k] += r.ho[k];
      go[k] += r.go[k];
    }
    total.sse += r.sse;
    total.values += r.values;
  }
  // Assemble the lower triangle of J^T J and J^T e in the network's parameter order.
  auto put = [&](Eigen::Index a, Eigen::Index b, double v) {
    if (a >= b)
      total.JtJ(a, b) += v;
    else
      total.JtJ(b, a) += v;
  };
  for (Eigen::Index p = 0; p < nh; ++p) {
    for (Eigen::Index q = 0; q <= p; ++q) put(hidden_index(p), hidden_index(q), hh(p, q));
    total.Jte[hidden_index(p)] = gh[p];
  }
  for (int k = 0; k < O; ++k)
    for (Eigen::Index m = 0; m < no; ++m) {
      for (Eigen::Index p = 0; p < nh; ++p)
        put(output_index(k, m), hidden_index(p), ho[static_cast<std::size_t>(k)](p, m));
      for (Eigen::Index m2 = 0; m2 <= m; ++m2) put(output_index(k, m), output_index(k, m2), oo(m, m2));
      total.Jte[output_index(k, m)] = go[static_cast<std::size_t>(k)][m];
    }
  return total;
}

// J^T J, J^T e and the SSE over the samples `index`, in unit scaling (e = y - target).
Normal accumulate(const Network& net,
                  const TrainingData& d,
                  const std::vector<std::size_t>& index,
                  unsigned threads,
                  bool structured = true) {
  if (structured && net.sizes().size() == 3) return accumulate_one_hidden(net, d, index, threads);
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());
  const int n_out = net.sizes().back();
  const std::size_t chunks = (index.size() + kChunk - 1) / kChunk;
  std::vector<Normal> part(chunks);
  const double* theta = net.parameters().data();
  const std::vector<std::size_t>& offsets = net.offsets();
  parallel_for(chunks, threads, [&](std::size_t c) {
    const std::size_t first = c * kChunk, last = std::min(index.size(), first + kChunk);
    const Eigen::Index rows = static_cast<Eigen::Index>((last - first) * static_cast<std::size_t>(n_out));
    Eigen::MatrixXd J(rows, P);
    Eigen::VectorXd e(rows);
    Workspace w(net.sizes());
    std::vector<double> y(static_cast<std::size_t>(n_out));
    for (std::size_t s = first; s < last; ++s) {
      const std::size_t i = index[s];
      const Eigen::Index r = static_cast<Eigen::Index>((s - first) * static_cast<std::size_t>(n_out));
      jacobian_at(net.sizes(), offsets, theta, d.inputs.col(static_cast<Eigen::Index>(i)).data(), w, y.data(),
                  J.block(r, 0, n_out, P));
      for (int k = 0; k < n_out; ++k)
        e[r + k] = y[static_cast<std::size_t>(k)] - d.targets(k, static_cast<Eigen::Index>(i));
    }
    Normal& n = part[c];
    n.JtJ = Eigen::MatrixXd::Zero(P, P);
    n.JtJ.selfadjointView<Eigen::Lower>().rankUpdate(J.transpose());
    n.Jte.noalias() = J.transpose() * e;
    n.sse = e.squaredNorm();
    n.values = static_cast<std::size_t>(rows);
  });
  Normal total;
  total.JtJ = Eigen::MatrixXd::Zero(P, P);
  total.Jte = Eigen::VectorXd::Zero(P);
  for (const Normal& n : part) {
    total.JtJ += n.JtJ;
    total.Jte += n.Jte;
    total.sse += n.sse;
    total.values += n.values;
  }
  return total;
}

double sse_of(const Network& net,
              const TrainingData& d,
              const std::vector<std::size_t>& index,
              unsigned threads,
              std::size_t& values) {
  const std::size_t chunks = (index.size() + kChunk - 1) / kChunk;
  std::vector<double> part(chunks, 0.0);
  const int n_in = net.sizes().front();
  parallel_for(chunks, threads, [&](std::size_t c) {
    const std::size_t first = c * kChunk, last = std::min(index.size(), first + kChunk);
    Eigen::MatrixXd X(n_in, static_cast<Eigen::Index>(last - first));
    Eigen::MatrixXd T(d.targets.rows(), X.cols());
    for (std::size_t s = first; s < last; ++s) {
      X.col(static_cast<Eigen::Index>(s - first)) = d.inputs.col(static_cast<Eigen::Index>(index[s]));
      T.col(static_cast<Eigen::Index>(s - first)) = d.targets.col(static_cast<Eigen::Index>(index[s]));
    }
    part[c] = (net.forward_batch(X) - T).squaredNorm();
  });
  double total = 0;
  for (double p : part) total += p;
  values = index.size() * static_cast<std::size_t>(net.sizes().back());
  return total;
}

std::vector<std::size_t> indices_of(const TrainingData& d, int subset) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < d.subset.size(); ++i)
    if (subset < 0 || d.subset[i] == subset) out.push_back(i);
  return out;
}

double mse(const Network& net, const TrainingData& d, const std::vector<std::size_t>& index, unsigned threads) {
  if (index.empty()) return 0.0;
  std::size_t values = 0;
  const double s = sse_of(net, d, index, threads, values);
  return s / static_cast<double>(values);
}

}  // namespace

NormalEquations normal_equations(const Network& net, const TrainingData& data, int subset, bool structured) {
  Normal n = accumulate(net, data, indices_of(data, subset), 0, structured);
  NormalEquations out;
  out.JtJ = n.JtJ.selfadjointView<Eigen::Lower>();
  out.Jte = n.Jte;
  out.sse = n.sse;
  return out;
}

double subset_mse(const Network& net, const TrainingData& data, int subset) {
  return mse(net, data, indices_of(data, subset), 0);
}

TrainSummary train(Network& net, const TrainingData& d, const TrainOptions& o) {
  o.validate();
  if (d.inputs.cols() != static_cast<Eigen::Index>(d.subset.size()) || d.targets.cols() != d.inputs.cols())
    throw Error("training data: inputs, targets and subsets differ in size");
  const std::vector<std::size_t> train_i = indices_of(d, 0), val_i = indices_of(d, 1), test_i = indices_of(d, 2);
  if (train_i.empty()) throw_usage("the training subset is empty: give more samples or a larger training ratio");
  const bool validating = !val_i.empty();
  const unsigned threads = o.threads;
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());

  TrainSummary summary;
  Eigen::VectorXd theta = net.parameters();
  Eigen::VectorXd best_theta = theta;
  double mu = o.mu, lr = o.learning_rate;
  Eigen::VectorXd momentum_step = Eigen::VectorXd::Zero(P);

  Normal normal = accumulate(net, d, train_i, threads);
  double perf = normal.sse / static_cast<double>(normal.values);
  auto gradient_norm = [&] { return 2.0 * normal.Jte.norm(); };  // of the training SSE
  auto record = [&](int epoch) {
    EpochRecord r;
    r.epoch = epoch;
    r.train_mse = perf;
    r.val_mse = mse(net, d, val_i, threads);
    r.test_mse = mse(net, d, test_i, threads);
    r.mu = o.trainer == Trainer::lm ? mu : lr;
    r.gradient = gradient_norm();
    summary.epochs.push_back(r);
    return r;
  };
  EpochRecord first = record(0);
  double best_val = validating ? first.val_mse : first.train_mse;
  int fails = 0;
  summary.best_epoch = 0;
  summary.stop_reason = StopReason::max_epochs;
  for (int epoch = 1; epoch <= o.max_epochs; ++epoch) {
    if (perf <= o.goal_mse) {
      summary.stop_reason = StopReason::goal_met;
      break;
    }
    if (gradient_norm() < o.min_gradient) {
      summary.stop_reason = StopReason::min_gradient;
      break;
    }
    bool stepped = false;
    if (o.trainer == Trainer::lm) {
      // Damped Gauss-Newton steps until one lowers the training error (never accept a rise).
      const Eigen::MatrixXd H = normal.JtJ.selfadjointView<Eigen::Lower>();
      while (mu <= o.mu_max) {
        Eigen::MatrixXd A = H;
        A.diagonal().array() += mu;
        const Eigen::VectorXd step = -A.ldlt().solve(normal.Jte);
        net.set_parameters(theta + step);
        const double trial = mse(net, d, train_i, threads);
        if (trial < perf) {
          theta += step;
          mu = std::max(mu * o.mu_dec, 1e-20);
          stepped = true;
          break;
        }
        mu *= o.mu_inc;
      }
      if (!stepped) {
        net.set_parameters(theta);
        summary.stop_reason = StopReason::mu_max;
        break;
      }
    } else {
      // Gradient of the training MSE: 2 J^T e / values.
      const Eigen::VectorXd g = 2.0 * normal.Jte / static_cast<double>(normal.values);
      if (o.trainer == Trainer::gd) {
        theta -= lr * g;
        net.set_parameters(theta);
      } else {
        momentum_step = o.momentum * momentum_step - (1.0 - o.momentum) * lr * g;
        net.set_parameters(theta + momentum_step);
        const double trial = mse(net, d, train_i, threads);
        if (trial > perf * o.max_perf_inc) {
          // Too large a rise: discard the step and the momentum, slow down.
          lr *= o.lr_dec;
          momentum_step.setZero();
          net.set_parameters(theta);
        } else {
          if (trial < perf) lr *= o.lr_inc;
          theta += momentum_step;
        }
      }
    }
    normal = accumulate(net, d, train_i, threads);
    perf = normal.sse / static_cast<double>(normal.values);
    const EpochRecord r = record(epoch);
    const double check = validating ? r.val_mse : r.train_mse;
    if (check < best_val) {
      best_val = check;
      best_theta = theta;
      summary.best_epoch = epoch;
      fails = 0;
    } else if (validating && ++fails >= o.max_fail) {
      summary.stop_reason = StopReason::validation;
      summary.max_fail = o.max_fail;
      break;
    }
  }
  summary.best_val_mse = best_val;
  net.set_parameters(best_theta);
  return summary;
}

}  // namespace gyrocal
