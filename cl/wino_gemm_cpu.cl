// The block product shared by the Winograd kernels (cl/conv_wino_cpu.cl, cl/conv_wino4_cpu.cl;
// included, not built on its own): mo[r][t] = sum over ci < C of u[ci][r] vp[ci][t] for RO out
// channels x TB tiles, u (C x RO) and vp (C x TB) contiguous, RO x VT float16 accumulators.
#ifndef WINO_GEMM_CPU_CL
#define WINO_GEMM_CPU_CL
// Lane interleaves for the output stores: (a0 b0 a1 b1 .. a7 b7), (a8 b8 .. a15 b15). Clang's
// __builtin_shufflevector: PoCL's shuffle2 with the same constant masks compiled to about twice
// the shuffles plus blends (F(4x4)'s kernel: 681 shuffles and 312 blends against 393 and 96).
#define SV_LO(a, b) __builtin_shufflevector(a, b, 0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23)
#define SV_HI(a, b) __builtin_shufflevector(a, b, 8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31)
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
