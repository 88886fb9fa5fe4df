// The F(4x4, 3x3) input transform shared by cl/conv_wino4_cpu.cl and cl/conv_wino4_grad_cpu.cl
// (included, not built on its own).
#ifndef WINO4_TRANSFORMS_CPU_CL
#define WINO4_TRANSFORMS_CPU_CL
// (o0 .. o5) = B^T (d0 .. d5)
#define WINO4_BT(d0, d1, d2, d3, d4, d5, o0, o1, o2, o3, o4, o5) \
  {                                                             \
    o0 = fma(4.f, d0, fma(-5.f, d2, d4));                        \
    o1 = fma(-4.f, d1 + d2, d3 + d4);                            \
    o2 = fma(4.f, d1 - d2, d4 - d3);                             \
    o3 = fma(2.f, d3 - d1, d4 - d2);                             \
    o4 = fma(2.f, d1 - d3, d4 - d2);                             \
    o5 = fma(4.f, d1, fma(-5.f, d3, d5));                        \
  }
#endif
