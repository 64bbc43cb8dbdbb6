// The network's vector kernels: tanh over an array, the trainer's sums of outer products and the
// Cholesky solve of its damped normal equations, and the whole one-hidden-layer network over arrays of samples, each on
// the widest vector unit the CPU has (AVX-512, AVX2, or the portable path of the baseline instruction set), chosen at
// run time.
//
// tanh_array does the same IEEE operations on each lane in the same order on every path (its file
// is compiled without contraction into fused multiply-adds), so the paths give the same bits, a
// value's result does not depend on its place in the array, and training, which uses it, gives
// the same weights on every machine. predict_folded is built for speed: fused multiply-adds where
// the CPU has them, a shorter polynomial and one division per five hidden units; its error bound
// is stated below and its paths agree to within it.
#pragma once

#include <cstddef>
#include <string_view>
#include <vector>

namespace gyrocal::internal {

enum class VectorPath {
  portable,  // SSE2, the x86-64 baseline (or the compiler's own on another architecture)
  avx2,      // AVX2 with FMA
  avx512,    // AVX-512F
};

// The widest path this CPU and its operating system support.
VectorPath best_vector_path();
bool vector_path_supported(VectorPath path);
std::string_view vector_path_name(VectorPath path);  // "portable (SSE2)", "AVX2", "AVX-512"

// tanh(z) = sign(z) (1 - e) / (1 + e), e = exp(-2 |z|), with exp by Cody-Waite reduction to
// |r| <= ln(2)/2 and its Taylor polynomial of degree 12 (truncation below 2e-16 relative);
// |z| > 20 gives +-1 and NaN gives NaN. The largest error against the correctly rounded tanh,
// measured over 2 million points of [-20, 20] (tests/unit/models/test_vector_kernels.cpp), is
// kTanhMaxError, absolute. out may be in.
inline constexpr double kTanhMaxError = 4e-16;
void tanh_array(const double* in, double* out, std::size_t n, VectorPath path);
inline void tanh_array(const double* in, double* out, std::size_t n) { tanh_array(in, out, n, best_vector_path()); }

// S += B^T B on and below the diagonal, for B of rows x cols (column-major, leading dimension
// ldb; rows a multiple of kGramLanes) and S of cols x cols (leading dimension lds). Each entry is
// summed in kGramLanes partial sums, row r into sum r mod kGramLanes in the order of the rows,
// and those added in a fixed tree, so every path gives the same bits.
inline constexpr std::size_t kGramLanes = 8;
void gram_lower(
    const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds, VectorPath path);
inline void gram_lower(
    const double* B, std::size_t rows, std::size_t cols, std::size_t ldb, double* S, std::size_t lds) {
  gram_lower(B, rows, cols, ldb, S, lds, best_vector_path());
}

// x = A^-1 b for A (n x n, column-major, leading dimension lda) symmetric positive definite, from
// its lower triangle, by Cholesky in place: L overwrites the lower triangle and L^T the strict
// upper one, so that both triangular solves run down contiguous columns. Every step is an
// elementwise update of a column (no reduction is reordered), so every path gives the same bits.
// False where A is not positive definite to rounding (A is then left part-factored).
bool cholesky_solve(double* A, std::size_t n, std::size_t lda, const double* b, double* x, VectorPath path);
inline bool cholesky_solve(double* A, std::size_t n, std::size_t lda, const double* b, double* x) {
  return cholesky_solve(A, n, lda, b, x, best_vector_path());
}

// A network with 3 inputs, one tanh hidden layer of H units and 3 linear outputs, with the input
// and output scalings folded into its weights and tanh(z) written as 2 / (1 + exp(-2 z)) - 1:
// y = b2 + W2 s, s_h = 1 / (1 + exp(g_h)), g = b1 + W1 x, with x and y in the model's units (deg/s).
struct FoldedNetwork {
  int hidden = 0;
  std::vector<double> w1;  // H x 3, row-major
  std::vector<double> b1;  // H
  std::vector<double> w2;  // 3 x H, row-major
  std::vector<double> b2;  // 3
};
// A 3-H-3 network's weights theta (Network's order) and its scalings, folded.
FoldedNetwork fold_network(const double* theta,
                           int hidden,
                           const double in_min[3],
                           const double in_max[3],
                           const double out_min[3],
                           const double out_max[3]);
// out[k][s] for in[k][s], k = 0..2, s < n (structure of arrays; out[k] may be in[k]). tanh is
// 2 / (1 + exp(-2 z)) - 1 with -2 z clamped to [-40, 40], exp by the same reduction as tanh_array
// and a polynomial of degree 9 (interpolating exp at the 10 Chebyshev nodes of [-ln 2 / 2, ln 2 / 2];
// relative error below kPredictExpError), and 1 / (1 + e) of up to five units from one division
// of their product. Against exact arithmetic, output k errs by at most
// predict_error_bound(net, X)[k] for inputs of magnitude at most X (kPredictExpError and every
// rounding, summed over the terms).
inline constexpr double kPredictExpError = 2.1e-14;
std::vector<double> predict_error_bound(const FoldedNetwork& net, double max_abs_input);
void predict_folded(
    const FoldedNetwork& net, const double* const in[3], double* const out[3], std::size_t n, VectorPath path);

}  // namespace gyrocal::internal
