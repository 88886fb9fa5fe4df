// The block product shared by the Winograd kernels (cl/conv_wino_cpu.cl, cl/conv_wino4_cpu.cl;
// included, not built on its own): mo[r][t] = sum over ci < C of u[ci][r] vp[ci][t] for RO out
// channels x TB tiles, u (C x RO) and vp (C x TB) contiguous, RO x VT float16 accumulators.
#ifndef WINO_GEMM_CPU_CL
#define WINO_GEMM_CPU_CL
__attribute__((always_inline)) inline void wino_block_gemm(int C, __global const float* vp, __global const float* u,
                                                           __global float* mo) {
  float16 acc[RO][VT];
#pragma unroll
  for (int r = 0; r < RO; ++r)
#pragma unroll
    for (int v = 0; v < VT; ++v) acc[r][v] = 0.f;
  for (int ci = 0; ci < C; ++ci) {
    float16 vv[VT];
#pragma unroll
    for (int v = 0; v < VT; ++v) vv[v] = vload16(v, vp);
#pragma unroll
    for (int r = 0; r < RO; ++r) {
      const float16 b = (float16)(u[r]);
#pragma unroll
      for (int v = 0; v < VT; ++v) acc[r][v] = fma(b, vv[v], acc[r][v]);
    }
    vp += TB;
    u += RO;
  }
#pragma unroll
  for (int r = 0; r < RO; ++r)
#pragma unroll
    for (int v = 0; v < VT; ++v) vstore16(acc[r][v], v, mo + r * TB);
}
#endif
