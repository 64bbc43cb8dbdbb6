// The network's forward and backward passes at one sample, shared by the network and its trainers.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <vector>

#include "vector_kernels.hpp"

namespace gyrocal::internal {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// tanh in place, as tanh_array computes it (vector_kernels.hpp: within kTanhMaxError of the
// correctly rounded value, the same bits on every instruction set). Every pass uses this one
// function, so outputs, Jacobians and errors agree exactly.
inline void activate(double* z, std::size_t n) { tanh_array(z, z, n); }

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
    if (l + 1 < layers) activate(w.a[l + 1].data(), static_cast<std::size_t>(w.a[l + 1].size()));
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

}  // namespace gyrocal::internal
