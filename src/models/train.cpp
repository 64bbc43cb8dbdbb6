// The trainers: Levenberg-Marquardt (trainlm) and gradient descent (traingd, traingdx), with
// early stopping on the validation subset.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fmt/format.h>
#include <map>

#include "gyrocal/core/enum_table.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/json.hpp"
#include "gyrocal/core/parallel.hpp"
#include "gyrocal/models/network.hpp"

#include "network_internal.hpp"

namespace gyrocal {

using namespace internal;  // the network's passes, shared with network.cpp

// ---------------------------------------------------------------- training

Trainer parse_trainer(const std::string& name) { return kTrainers.parse(name); }

std::string to_string(Trainer t) { return std::string(kTrainers.name(t)); }

void TrainOptions::validate() const {
  // Every epoch is recorded (the performance plot), so the count is bounded.
  if (max_epochs < 0 || max_epochs > kMaxEpochs) throw_usage(fmt::format("--epochs must be from 0 to {}", kMaxEpochs));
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

TrainingData summarise_groups(const TrainingData& d, const std::vector<std::size_t>& group) {
  const Eigen::Index n_in = d.inputs.rows(), n = d.inputs.cols();
  if (group.size() != static_cast<std::size_t>(n) || d.subset.size() != group.size() || d.targets.cols() != n ||
      (!d.weight.empty() && d.weight.size() != group.size()))
    throw Error("training data: inputs, targets, subsets, weights and groups differ in size");
  auto weight = [&](Eigen::Index i) { return d.weight.empty() ? 1.0 : d.weight[static_cast<std::size_t>(i)]; };
  // Each (group, subset) pair in the order of its first sample; runs of one pair looked up once.
  std::map<std::pair<std::size_t, int>, std::size_t> id;
  std::vector<std::size_t> of(static_cast<std::size_t>(n));
  std::vector<Eigen::Index> first;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    if (i > 0 && group[u] == group[u - 1] && d.subset[u] == d.subset[u - 1]) {
      of[u] = of[u - 1];
      continue;
    }
    const auto [it, added] = id.try_emplace({group[u], d.subset[u]}, first.size());
    if (added) first.push_back(i);
    of[u] = it->second;
  }
  const std::size_t groups = first.size();
  std::vector<double> total(groups, 0.0);
  std::vector<Eigen::VectorXd> mean(groups, Eigen::VectorXd::Zero(n_in));
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::size_t g = of[static_cast<std::size_t>(i)];
    if (d.targets.col(i) != d.targets.col(first[g]))
      throw Error(fmt::format("training data: samples {} and {} of one group differ in target", first[g] + 1, i + 1));
    total[g] += weight(i);
    mean[g].noalias() += weight(i) * d.inputs.col(i);
  }
  for (std::size_t g = 0; g < groups; ++g) mean[g] /= total[g];
  // The covariance about the exact mean, in a second pass (no cancellation of large means).
  std::vector<Eigen::MatrixXd> cov(groups, Eigen::MatrixXd::Zero(n_in, n_in));
  Eigen::VectorXd delta(n_in);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::size_t g = of[static_cast<std::size_t>(i)];
    delta.noalias() = d.inputs.col(i) - mean[g];
    const double w = weight(i);
    for (Eigen::Index c = 0; c < n_in; ++c)
      for (Eigen::Index r = c; r < n_in; ++r) cov[g](r, c) += w * delta[r] * delta[c];
  }
  std::vector<GroupStatistics> stats(groups);
  for (std::size_t g = 0; g < groups; ++g) {
    stats[g].total = total[g];
    stats[g].mean = std::move(mean[g]);
    stats[g].scatter = std::move(cov[g]);
    stats[g].target = d.targets.col(first[g]);
    stats[g].subset = d.subset[static_cast<std::size_t>(first[g])];
  }
  return group_points(stats);
}

TrainingData group_points(const std::vector<GroupStatistics>& groups) {
  TrainingData out;
  if (groups.empty()) return out;
  const Eigen::Index n_in = groups.front().mean.size();
  const Eigen::Index points = 2 * n_in * static_cast<Eigen::Index>(groups.size());
  out.inputs.resize(n_in, points);
  out.targets.resize(groups.front().target.size(), points);
  Eigen::Index k = 0;
  for (const GroupStatistics& g : groups) {
    const Eigen::MatrixXd c = g.scatter.selfadjointView<Eigen::Lower>().toDenseMatrix() / g.total;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c);
    for (Eigen::Index j = 0; j < n_in; ++j) {
      const Eigen::VectorXd offset =
          std::sqrt(static_cast<double>(n_in) * std::max(0.0, eig.eigenvalues()[j])) * eig.eigenvectors().col(j);
      for (const double sign : {1.0, -1.0}) {
        out.inputs.col(k) = g.mean + sign * offset;
        out.targets.col(k) = g.target;
        out.subset.push_back(g.subset);
        out.weight.push_back(g.total / static_cast<double>(2 * n_in));
        ++k;
      }
    }
  }
  return out;
}

namespace {

constexpr std::size_t kChunk = 2048;  // samples per accumulation chunk (fixed: results do not depend on threads)

// One subset's samples, copied once into contiguous columns so that every pass reads them in order.
struct Subset {
  Eigen::MatrixXd X, T;  // inputs and targets, one sample per column
  Eigen::RowVectorXd w;  // weights (empty: 1 each)
  double weight = 0;     // their sum (the count when unweighted)
  Eigen::Index size() const { return X.cols(); }
  std::size_t chunks() const { return (static_cast<std::size_t>(X.cols()) + kChunk - 1) / kChunk; }
  // Columns of chunk c: first and count.
  std::pair<Eigen::Index, Eigen::Index> chunk(std::size_t c) const {
    const Eigen::Index first = static_cast<Eigen::Index>(c * kChunk);
    return {first, std::min<Eigen::Index>(static_cast<Eigen::Index>(kChunk), X.cols() - first)};
  }
};

// The samples of one subset (-1: all), in their order.
Subset gather(const TrainingData& d, int subset) {
  std::vector<Eigen::Index> cols;
  for (std::size_t i = 0; i < d.subset.size(); ++i)
    if (subset < 0 || d.subset[i] == subset) cols.push_back(static_cast<Eigen::Index>(i));
  const Eigen::Index n = static_cast<Eigen::Index>(cols.size());
  Subset s;
  s.X.resize(d.inputs.rows(), n);
  s.T.resize(d.targets.rows(), n);
  if (!d.weight.empty()) s.w.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    s.X.col(k) = d.inputs.col(cols[static_cast<std::size_t>(k)]);
    s.T.col(k) = d.targets.col(cols[static_cast<std::size_t>(k)]);
    if (!d.weight.empty()) s.w[k] = d.weight[static_cast<std::size_t>(cols[static_cast<std::size_t>(k)])];
  }
  s.weight = d.weight.empty() ? static_cast<double>(n) : s.w.sum();
  return s;
}

struct Normal {
  Eigen::MatrixXd JtJ;  // lower triangle filled
  Eigen::VectorXd Jte;
  double sse = 0;
  double values = 0;  // output values counted, each sample by its weight
};

// Per-thread scratch of one chunk's pass, in buffers that only grow: an epoch on a small subset
// allocates nothing.
struct ChunkScratch {
  std::vector<double> x, a, e, b;
};
ChunkScratch& chunk_scratch() {
  thread_local ChunkScratch s;
  return s;
}
using MatrixView = Eigen::Map<Eigen::MatrixXd>;
MatrixView view(std::vector<double>& buffer, Eigen::Index rows, Eigen::Index cols) {
  const auto need = static_cast<std::size_t>(rows * cols);
  if (buffer.size() < need) buffer.resize(need);
  return {buffer.data(), rows, cols};
}

// One chunk's inputs X (M x I), hidden activations A (M x H) and errors E = y - target (M x O),
// one row per sample (unweighted).
struct ChunkPass {
  MatrixView X, A, E;
};

// The hidden activations and errors of every chunk of the training subset at the parameters of
// the last trial, so that an accepted trial's forward pass is not repeated by the accumulation
// that follows it (the same operations on the same values: the same bits). Kept only for subsets
// of at most kKeptSamples samples, so that it never costs more than a few megabytes.
constexpr Eigen::Index kKeptSamples = Eigen::Index{1} << 16;
struct KeptPass {
  std::vector<std::vector<double>> a, e;  // per chunk: M x H and M x O
  bool valid = false;
};

// A network with one hidden layer's weights, as views of its parameters.
struct OneHidden {
  int I, H, O;
  Eigen::Map<const RowMajor> W1, W2;
  Eigen::Map<const Eigen::VectorXd> b1, b2;
  explicit OneHidden(const Network& net)
      : I(net.sizes()[0]),
        H(net.sizes()[1]),
        O(net.sizes()[2]),
        W1(net.parameters().data(), H, I),
        W2(net.parameters().data() + H * (I + 1), O, H),
        b1(net.parameters().data() + H * I, H),
        b2(net.parameters().data() + H * (I + 1) + O * H, O) {}
  // The pass of chunk (first, M) into the given buffers.
  ChunkPass errors(const Subset& d,
                   Eigen::Index first,
                   Eigen::Index M,
                   std::vector<double>& x,
                   std::vector<double>& a,
                   std::vector<double>& e) const {
    ChunkPass c{view(x, M, I), view(a, M, H), view(e, M, O)};
    c.X = d.X.middleCols(first, M).transpose();
    c.A.noalias() = c.X.lazyProduct(W1.transpose());
    c.A.rowwise() += b1.transpose();
    activate(c.A.data(), static_cast<std::size_t>(M * H));
    c.E = -d.T.middleCols(first, M).transpose();
    c.E.noalias() += c.A.lazyProduct(W2.transpose());
    c.E.rowwise() += b2.transpose();
    return c;
  }
  ChunkPass errors(const Subset& d, Eigen::Index first, Eigen::Index M, ChunkScratch& w) const {
    return errors(d, first, M, w.x, w.a, w.e);
  }
  // Chunk c's pass as `kept` holds it, with its inputs in the thread's scratch.
  ChunkPass kept(
      const Subset& d, Eigen::Index first, Eigen::Index M, ChunkScratch& w, KeptPass& k, std::size_t c) const {
    ChunkPass p{view(w.x, M, I), view(k.a[c], M, H), view(k.e[c], M, O)};
    p.X = d.X.middleCols(first, M).transpose();
    return p;
  }
};

// Where each entry of the sums of accumulate_one_hidden goes in the network's parameters: hidden
// weight (i, j) (j == I: the bias) and output weight (k, m) (m == H: the bias). Made once per
// shape.
struct OneHiddenLayout {
  int I = -1, H = -1, O = -1;
  std::vector<Eigen::Index> hidden, unit;  // per hidden entry p: its parameter and its unit i
  std::vector<Eigen::Index> output;        // per (k, m), k * (H + 1) + m: its parameter
  void make(int inputs, int hidden_units, int outputs) {
    if (inputs == I && hidden_units == H && outputs == O) return;
    I = inputs, H = hidden_units, O = outputs;
    const Eigen::Index nh = H * (I + 1);
    hidden.resize(static_cast<std::size_t>(nh));
    unit.resize(static_cast<std::size_t>(nh));
    for (Eigen::Index c = 0; c < nh; ++c) {
      const Eigen::Index i = c / (I + 1), j = c % (I + 1);
      hidden[static_cast<std::size_t>(c)] = j < I ? i * I + j : H * I + i;
      unit[static_cast<std::size_t>(c)] = i;
    }
    output.resize(static_cast<std::size_t>(O * (H + 1)));
    for (int k = 0; k < O; ++k)
      for (Eigen::Index m = 0; m <= H; ++m)
        output[static_cast<std::size_t>(k * (H + 1) + m)] = m < H ? nh + k * H + m : nh + O * H + k;
  }
};

// The accumulation's buffers, kept by the thread that trains: an epoch allocates nothing.
struct AccumulateWork {
  OneHiddenLayout layout;
  std::vector<Eigen::MatrixXd> part;  // per chunk: lower triangle of sum w b b^T
  Eigen::MatrixXd S, V;
};
AccumulateWork& accumulate_work() {
  thread_local AccumulateWork w;
  return w;
}

// Sizes `n` to P x P and P and zeroes it.
void reset(Normal& n, Eigen::Index P) {
  n.JtJ.setZero(P, P);
  n.Jte.setZero(P);
  n.sse = 0;
  n.values = 0;
}

// The same sums for a network with one hidden layer, from the structure of its Jacobian. The row
// of output k is [W2(k,i) s_i [x;1] for each hidden unit i | [a;1] in output block k], with
// s = 1 - a^2. With z = s (x) [x;1] (one entry per hidden weight), the sums over the outputs
// factor out of the sums over the samples:
//   hidden-hidden  (W2^T W2)(i,i') * sum w z z^T
//   hidden-output  W2(k,i)         * sum w z [a;1]^T
//   output-output  delta(k,k')     * sum w [a;1][a;1]^T
//   J^T e          sum_k W2(k,i) sum w e_k z   and   sum w [a;1] e_k
// so each sample costs one rank update of b = [z; a; 1; e] (H (I+1) + H + 1 + O entries), whose
// sum of outer products holds every sum above and the SSE. `kept`, when valid, holds this
// network's forward pass over d.
void accumulate_one_hidden(const Network& net, const Subset& d, unsigned threads, KeptPass* kept, Normal& total) {
  const OneHidden n(net);
  const int I = n.I, H = n.H, O = n.O;
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());
  const Eigen::Index nh = H * (I + 1), no = H + 1, nb = nh + no + O;
  AccumulateWork& work = accumulate_work();
  work.layout.make(I, H, O);
  const OneHiddenLayout& at = work.layout;
  work.part.resize(d.chunks());
  const bool reuse = kept != nullptr && kept->valid;
  parallel_for(work.part.size(), threads, [&](std::size_t c) {
    const auto [first, M] = d.chunk(c);
    ChunkScratch& w = chunk_scratch();
    const ChunkPass pass = reuse ? n.kept(d, first, M, w, *kept, c) : n.errors(d, first, M, w);
    // Rows past the chunk's samples stay zero: gram_lower sums whole groups of kGramLanes rows.
    const Eigen::Index rows =
        static_cast<Eigen::Index>((static_cast<std::size_t>(M) + kGramLanes - 1) / kGramLanes * kGramLanes);
    MatrixView B = view(w.b, rows, nb);
    B.bottomRows(rows - M).setZero();
    for (Eigen::Index i = 0; i < H; ++i) {
      for (Eigen::Index r = 0; r < M; ++r) {
        const double s = 1.0 - pass.A(r, i) * pass.A(r, i);
        for (Eigen::Index j = 0; j < I; ++j) B(r, i * (I + 1) + j) = s * pass.X(r, j);
        B(r, i * (I + 1) + I) = s;
      }
    }
    B.block(0, nh, M, H) = pass.A;
    B.block(0, nh + H, M, 1).setOnes();
    B.block(0, nh + no, M, O) = pass.E;
    // Weighted: every Jacobian row and residual of sample s carries sqrt(w_s).
    if (d.w.size() > 0) B.topRows(M).array().colwise() *= d.w.segment(first, M).transpose().array().sqrt();
    work.part[c].setZero(nb, nb);
    gram_lower(B.data(), static_cast<std::size_t>(rows), static_cast<std::size_t>(nb), static_cast<std::size_t>(rows),
               work.part[c].data(), static_cast<std::size_t>(nb));
  });
  Eigen::MatrixXd& S = work.S;  // lower triangle of sum w b b^T
  S.setZero(nb, nb);
  for (const Eigen::MatrixXd& p : work.part) S += p;
  const Eigen::Index e0 = nh + no;  // first error row of S
  reset(total, P);
  total.values = d.weight * O;
  for (int k = 0; k < O; ++k) total.sse += S(e0 + k, e0 + k);
  work.V.noalias() = n.W2.transpose() * n.W2;  // H x H
  const Eigen::MatrixXd& V = work.V;
  // Assemble the lower triangle of J^T J and J^T e in the network's parameter order. Every output
  // weight comes after every hidden one, and within output k the bias after the weights.
  for (Eigen::Index p = 0; p < nh; ++p) {
    const std::size_t up = static_cast<std::size_t>(p);
    const Eigen::Index a = at.hidden[up], i = at.unit[up];
    for (Eigen::Index q = 0; q <= p; ++q) {
      const std::size_t uq = static_cast<std::size_t>(q);
      const Eigen::Index b = at.hidden[uq];
      const double v = V(i, at.unit[uq]) * S(p, q);
      if (a >= b)
        total.JtJ(a, b) += v;
      else
        total.JtJ(b, a) += v;
    }
    double g = 0;
    for (int k = 0; k < O; ++k) g += n.W2(k, i) * S(e0 + k, p);
    total.Jte[a] = g;
  }
  for (int k = 0; k < O; ++k)
    for (Eigen::Index m = 0; m < no; ++m) {
      const Eigen::Index a = at.output[static_cast<std::size_t>(k * no + m)];
      for (Eigen::Index p = 0; p < nh; ++p)
        total.JtJ(a, at.hidden[static_cast<std::size_t>(p)]) +=
            n.W2(k, at.unit[static_cast<std::size_t>(p)]) * S(nh + m, p);
      for (Eigen::Index m2 = 0; m2 <= m; ++m2)
        total.JtJ(a, at.output[static_cast<std::size_t>(k * no + m2)]) += S(nh + m, nh + m2);
      total.Jte[a] = S(e0 + k, nh + m);
    }
}

// J^T J, J^T e and the SSE over a subset, in unit scaling (e = y - target).
// `kept`, when valid, holds the network's forward pass over d (one hidden layer only).
void accumulate(const Network& net,
                const Subset& d,
                unsigned threads,
                Normal& total,
                KeptPass* kept = nullptr,
                bool structured = true) {
  if (structured && net.sizes().size() == 3) return accumulate_one_hidden(net, d, threads, kept, total);
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());
  const int n_out = net.sizes().back();
  std::vector<Normal> part(d.chunks());
  const double* theta = net.parameters().data();
  const std::vector<std::size_t>& offsets = net.offsets();
  parallel_for(part.size(), threads, [&](std::size_t c) {
    const auto [first, M] = d.chunk(c);
    Eigen::MatrixXd J(M * n_out, P);
    Eigen::VectorXd e(M * n_out);
    Workspace w(net.sizes());
    std::vector<double> y(static_cast<std::size_t>(n_out));
    for (Eigen::Index s = 0; s < M; ++s) {
      const Eigen::Index i = first + s, r = s * n_out;
      jacobian_at(net.sizes(), offsets, theta, d.X.col(i).data(), w, y.data(), J.block(r, 0, n_out, P));
      for (int k = 0; k < n_out; ++k) e[r + k] = y[static_cast<std::size_t>(k)] - d.T(k, i);
      if (d.w.size() > 0) {
        J.middleRows(r, n_out) *= std::sqrt(d.w[i]);
        e.segment(r, n_out) *= std::sqrt(d.w[i]);
      }
    }
    Normal& n = part[c];
    n.JtJ = Eigen::MatrixXd::Zero(P, P);
    n.JtJ.selfadjointView<Eigen::Lower>().rankUpdate(J.transpose());
    n.Jte.noalias() = J.transpose() * e;
    n.sse = e.squaredNorm();
  });
  reset(total, P);
  total.values = d.weight * n_out;
  for (const Normal& n : part) {
    total.JtJ += n.JtJ;
    total.Jte += n.Jte;
    total.sse += n.sse;
  }
}

// Mean squared error over a subset (each sample by its weight), unit scaling; 0 for none. With
// `keep`, a network with one hidden layer leaves its pass there (valid) when d is small enough.
double mse(const Network& net, const Subset& d, unsigned threads, KeptPass* keep = nullptr) {
  if (d.size() == 0) return 0.0;
  std::vector<double> part(d.chunks(), 0.0);
  const bool one_hidden = net.sizes().size() == 3;
  if (keep != nullptr) {
    keep->valid = one_hidden && d.size() <= kKeptSamples;
    if (keep->valid) {
      keep->a.resize(d.chunks());
      keep->e.resize(d.chunks());
    }
  }
  parallel_for(part.size(), threads, [&](std::size_t c) {
    const auto [first, M] = d.chunk(c);
    if (one_hidden) {
      ChunkScratch& w = chunk_scratch();
      const ChunkPass pass = keep != nullptr && keep->valid
                                 ? OneHidden(net).errors(d, first, M, w.x, keep->a[c], keep->e[c])
                                 : OneHidden(net).errors(d, first, M, w);
      part[c] =
          d.w.size() > 0 ? pass.E.rowwise().squaredNorm().dot(d.w.segment(first, M).transpose()) : pass.E.squaredNorm();
      return;
    }
    const Eigen::RowVectorXd e2 =
        (net.forward_batch(d.X.middleCols(first, M)) - d.T.middleCols(first, M)).colwise().squaredNorm();
    part[c] = d.w.size() > 0 ? e2.dot(d.w.segment(first, M)) : e2.sum();
  });
  double total = 0;
  for (double p : part) total += p;
  return total / (d.weight * net.sizes().back());
}

}  // namespace

NormalEquations normal_equations(const Network& net, const TrainingData& data, int subset, bool structured) {
  Normal n;
  accumulate(net, gather(data, subset), 0, n, nullptr, structured);
  NormalEquations out;
  out.JtJ = n.JtJ.selfadjointView<Eigen::Lower>();
  out.Jte = n.Jte;
  out.sse = n.sse;
  return out;
}

double subset_mse(const Network& net, const TrainingData& data, int subset) {
  return mse(net, gather(data, subset), 0);
}

TrainSummary train(Network& net, const TrainingData& d, const TrainOptions& o) {
  o.validate();
  if (d.inputs.cols() != static_cast<Eigen::Index>(d.subset.size()) || d.targets.cols() != d.inputs.cols() ||
      (!d.weight.empty() && d.weight.size() != d.subset.size()))
    throw Error("training data: inputs, targets, subsets and weights differ in size");
  const Subset train_i = gather(d, 0), val_i = gather(d, 1), test_i = gather(d, 2);
  if (train_i.size() == 0) throw_usage("the training subset is empty: give more samples or a larger training ratio");
  const bool validating = val_i.size() > 0;
  const unsigned threads = o.threads;
  const Eigen::Index P = static_cast<Eigen::Index>(net.parameter_count());

  TrainSummary summary;
  Eigen::VectorXd theta = net.parameters();
  Eigen::VectorXd best_theta = theta;
  double mu = o.mu, lr = o.learning_rate;
  Eigen::VectorXd momentum_step = Eigen::VectorXd::Zero(P);

  Normal normal;
  accumulate(net, train_i, threads, normal);
  KeptPass kept;  // the accepted trial's forward pass over train_i
  Eigen::MatrixXd A(P, P);
  Eigen::VectorXd step(P), trial_theta(P);
  double perf = normal.sse / normal.values;
  auto gradient_norm = [&] { return 2.0 * normal.Jte.norm(); };  // of the training SSE
  auto record = [&](int epoch) {
    EpochRecord r;
    r.epoch = epoch;
    r.train_mse = perf;
    r.val_mse = mse(net, val_i, threads);
    r.test_mse = mse(net, test_i, threads);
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
    kept.valid = false;
    if (o.trainer == Trainer::lm) {
      // Damped Gauss-Newton steps until one lowers the training error (never accept a rise).
      // (J^T J + mu I) is positive definite for mu > 0: Cholesky, or LDL^T where rounding leaves it
      // short of that.
      while (mu <= o.mu_max) {
        A.triangularView<Eigen::Lower>() = normal.JtJ;
        A.diagonal().array() += mu;
        if (!cholesky_solve(A.data(), static_cast<std::size_t>(P), static_cast<std::size_t>(P), normal.Jte.data(),
                            step.data())) {
          A.triangularView<Eigen::Lower>() = normal.JtJ;
          A.diagonal().array() += mu;
          step = A.selfadjointView<Eigen::Lower>().ldlt().solve(normal.Jte);
        }
        step = -step;
        trial_theta = theta + step;
        net.set_parameters(trial_theta);
        const double trial = mse(net, train_i, threads, &kept);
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
      const Eigen::VectorXd g = 2.0 * normal.Jte / normal.values;
      if (o.trainer == Trainer::gd) {
        theta -= lr * g;
        net.set_parameters(theta);
      } else {
        momentum_step = o.momentum * momentum_step - (1.0 - o.momentum) * lr * g;
        net.set_parameters(theta + momentum_step);
        const double trial = mse(net, train_i, threads, &kept);
        if (trial > perf * o.max_perf_inc) {
          // Too large a rise: discard the step and the momentum, slow down.
          lr *= o.lr_dec;
          momentum_step.setZero();
          net.set_parameters(theta);
          kept.valid = false;
        } else {
          if (trial < perf) lr *= o.lr_inc;
          theta += momentum_step;
        }
      }
    }
    accumulate(net, train_i, threads, normal, &kept);
    perf = normal.sse / normal.values;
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
