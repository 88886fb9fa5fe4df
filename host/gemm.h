// Raw (non-differentiable) batched GEMM on device buffers; the differentiable matmul,
// linear and convolution ops are built on it.
#pragma once
#include "host/runtime.h"

namespace semm {

// Row-major C[b] = alpha * op(A[b]) * op(B[b]) + beta * C[b], b = 0..batch-1, where
//   op(A)[m,k] = ta ? A[k*lda + m] : A[m*lda + k]    (M x K)
//   op(B)[k,n] = tb ? B[n*ldb + k] : B[k*ldb + n]    (K x N)
//   C[m,n]     = C[m*ldc + n]
// Offsets and batch strides are in floats; a stride of 0 broadcasts that operand over the batch.
// beta == 0 never reads C (it may hold NaN garbage from the pool).
struct GemmDesc {
  bool ta = false, tb = false;
  int M = 0, N = 0, K = 0;
  float alpha = 1.f, beta = 0.f;
  int lda = 0, ldb = 0, ldc = 0;
  long offA = 0, offB = 0, offC = 0;
  int batch = 1;
  long strideA = 0, strideB = 0, strideC = 0;
  // CPU: one K chunk and no K split, so every element of C adds its K products in order whatever
  // M and N (a result that must not depend on how many columns, e.g. images, one call takes)
  bool whole_k = false;
};

// Dispatches on Runtime::flavor(): CPU-shaped (gemm_cpu) or GPU-shaped (gemm_gpu).
void gemm(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C);
// CPU-shaped: work-group size 1, register-blocked micro-kernel, no local memory, no barriers.
void gemm_cpu(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C);
// GPU-shaped: 16x16 work-groups, local-memory tiles, coalesced loads.
void gemm_gpu(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C);

}  // namespace semm
