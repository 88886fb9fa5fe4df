#include "host/gemm.h"

#include <stdexcept>
#include <string>

namespace semm {

static void validate(const GemmDesc& d) {
  if (d.M < 0 || d.N < 0 || d.K < 0 || d.batch < 1)
    throw std::invalid_argument("gemm: bad sizes M=" + std::to_string(d.M) + " N=" + std::to_string(d.N) +
                                " K=" + std::to_string(d.K) + " batch=" + std::to_string(d.batch));
}

void gemm(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C) {
  validate(d);
  if (d.M == 0 || d.N == 0) return;
  if (Runtime::get().flavor() == KernelFlavor::Cpu)
    gemm_cpu(d, A, B, C);
  else
    gemm_gpu(d, A, B, C);
}

void gemm_gpu(const GemmDesc& d, cl_mem A, cl_mem B, cl_mem C) {
  validate(d);
  const int TS = 16;
  cl_kernel k = Runtime::get().kernel("gemm_gpu", "gemm_tiled", "-DTS=16");
  launch(k, {round_up(size_t(d.N), TS), round_up(size_t(d.M), TS), size_t(d.batch)}, {size_t(TS), size_t(TS), 1},
         int(d.ta), int(d.tb), d.M, d.N, d.K, d.alpha, d.beta, A, d.offA, d.lda, d.strideA, B, d.offB, d.ldb,
         d.strideB, C, d.offC, d.ldc, d.strideC);
}

}  // namespace semm
