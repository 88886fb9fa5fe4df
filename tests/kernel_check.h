// Helpers of the kernel tests (test_gemm_kernels, test_fast_kernels): device buffers from and to
// host vectors, random inputs, the tolerance of a float32 dot product, and a vector-width scope.
//
// Tolerance. Every output is a float32 dot product of length K (GEMM) or C*kh*kw (conv). With
// FMA accumulation the worst-case rounding error is about K*u*sum|a_k b_k| (u = 2^-24 ~ 6e-8);
// the kernels' error behaves like a random walk, ~sqrt(K)*u*sum|a_k b_k|. We allow
//   |got - ref| <= 1e-5 * sqrt(K + 1) * scale + 1e-30,  scale = |alpha| sum_k |a_k b_k| + |beta c|,
// i.e. ~160 u*sqrt(K) of headroom over the random-walk estimate, yet still ~1e4 times below the
// error of a wrong or missing term (which is O(scale / K) at least for these random inputs).
#pragma once
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "host/runtime.h"

namespace semm::test {

inline BufferPtr upload(const std::vector<float>& h) {
  auto& rt = Runtime::get();
  BufferPtr b = rt.alloc(std::max<size_t>(1, h.size()) * sizeof(float));
  if (!h.empty())
    cl_check(
        clEnqueueWriteBuffer(rt.queue(), b->mem(), CL_TRUE, 0, h.size() * sizeof(float), h.data(), 0, nullptr, nullptr),
        "clEnqueueWriteBuffer");
  return b;
}
inline std::vector<float> download(const BufferPtr& b, size_t n) {
  auto& rt = Runtime::get();
  std::vector<float> h(n);
  if (n)
    cl_check(clEnqueueReadBuffer(rt.queue(), b->mem(), CL_TRUE, 0, n * sizeof(float), h.data(), 0, nullptr, nullptr),
             "clEnqueueReadBuffer");
  return h;
}
inline std::vector<float> randv(size_t n, std::mt19937& g) {
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> v(n);
  for (auto& x : v) x = u(g);
  return v;
}
inline double tol(long K, double scale) { return 1e-5 * std::sqrt(double(K) + 1.0) * scale + 1e-30; }

// The CPU kernels' register blocks differ per vector width (Runtime::simd): both sets of builds
// run here whatever the device's own width.
struct SimdScope {
  int was = Runtime::get().simd();
  explicit SimdScope(int floats) { Runtime::get().set_simd(floats); }
  ~SimdScope() { Runtime::get().set_simd(was); }
};

}  // namespace semm::test
