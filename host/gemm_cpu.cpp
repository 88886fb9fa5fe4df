#include "host/gemm.h"

namespace semm {

void gemm_cpu(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C) {
  const int RM = 4;
  cl_kernel k = Runtime::get().kernel("gemm_cpu", "gemm_block", "-DRM=4");
  launch(k, {size_t((d.N + 15) / 16), size_t((d.M + RM - 1) / RM), size_t(d.batch)}, {1, 1, 1}, int(d.ta), int(d.tb),
         d.M, d.N, d.K, d.alpha, d.beta, A, d.offA, d.lda, d.strideA, B, d.offB, d.ldb, d.strideB, C, d.offC, d.ldc,
         d.strideC);
}

}  // namespace semm
