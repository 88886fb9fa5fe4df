// A 16 x 16 transpose in registers, shared by cl/conv_ocvec_cpu.cl and cl/conv_s2w_cpu.cl
// (included, not built on its own).
#ifndef TRANSPOSE16_CPU_CL
#define TRANSPOSE16_CPU_CL
// r[i] (16 rows) -> r[i] = column i, by four rounds of zipping row i with row i + 8 (clang's
// __builtin_shufflevector: PoCL's shuffle2 with constant masks adds blends, see cl/wino_gemm_cpu.cl).
inline void transpose16(float16* r) {
  for (int round = 0; round < 4; ++round) {
    float16 o[16];
#pragma unroll
    for (int i = 0; i < 8; ++i) {
      o[2 * i] = __builtin_shufflevector(r[i], r[i + 8], 0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
      o[2 * i + 1] = __builtin_shufflevector(r[i], r[i + 8], 8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
    }
#pragma unroll
    for (int i = 0; i < 16; ++i) r[i] = o[i];
  }
}
#endif
