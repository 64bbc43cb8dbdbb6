// The lane types and loads of the vector kernels (vector_kernels.cpp, predict_kernel.cpp): GCC
// vector extensions (also clang's), which each kernel's target attribute compiles to SSE2, AVX2
// or AVX-512. The helpers take vectors by reference (a wide vector passed by value in a function
// compiled for another instruction set would change the calling convention) and are inlined.
#pragma once

#include <cstring>

namespace gyrocal::internal::lanes {

using V2d = double __attribute__((vector_size(16)));
using V2l = long long __attribute__((vector_size(16)));
#if defined(__x86_64__)
using V4d = double __attribute__((vector_size(32)));
using V4l = long long __attribute__((vector_size(32)));
using V8d = double __attribute__((vector_size(64)));
using V8l = long long __attribute__((vector_size(64)));
#endif

template <class VD>
[[gnu::always_inline]] inline void load(VD& v, const double* p) {
  std::memcpy(&v, p, sizeof v);
}

template <class VD>
[[gnu::always_inline]] inline void store(double* p, const VD& v) {
  std::memcpy(p, &v, sizeof v);
}

}  // namespace gyrocal::internal::lanes
