// CPU-shaped weight gradient of a stride-2, pad-0 3x3 convolution with out channels in the
// lanes: gw[o][c][ky][kx] = sum over n and output pixels (oy, ox) of gy[n][o][oy][ox] *
// x[n][c][2 oy + ky][2 ox + kx]. The shape of the GEMM micro-kernel (cl/gemm_cpu.cl) with K the
// pixels: per pair of pixels 2 VO vector loads of gy (channels-last, 16 VO out channels), 15
// broadcasts of x read in place (the taps of one in channel) and 18 VO FMAs; no phase split, no
// unaligned vector loads (the pixel-lane kernel, conv3x3_bwd_w, loads 9 per 16 pixels and 3 channels).
//   x:    (N, C, IH, IW), IH >= 2 OH + 1, IW >= 2 OW + 1;
//   gyT:  gy of images N0 .. channels-last, (OH, OW, OP) each, OP a multiple of 16 VO, 0 past O;
//   part: part[chunk][o][c][t] for chunk = n * CPI + (rows RPC * k ..): the host sums the chunks.
#ifndef VO
#define VO 2
#endif
#include "transpose16_cpu.cl"

// gyT[n][p][o] (OP out channels, 0 past O) = gy[N0 + n][o][p] (planes of P pixels). Work-item (block
// of 16 pixels, group of 16 out channels, n): 16 row loads, a transpose in registers, 16 stores
// of whole 64-byte lines.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void gy_channels_last(int O, int P, int OP, int N0, __global const float* gy, __global float* gyT) {
  const int p0 = get_global_id(0) * 16, o0 = get_global_id(1) * 16, n = get_global_id(2);
  __global const float* src = gy + ((long)(N0 + n) * O + o0) * P + p0;
  float16 r[16];
  if (o0 + 16 <= O && p0 + 16 <= P) {
#pragma unroll
    for (int i = 0; i < 16; ++i) r[i] = vload16(0, src + (long)i * P);
  } else {
    for (int i = 0; i < 16; ++i) {
      float t[16];
      for (int j = 0; j < 16; ++j) t[j] = o0 + i < O && p0 + j < P ? src[(long)i * P + j] : 0.f;
      r[i] = vload16(0, t);
    }
  }
  transpose16(r);
  __global float* dst = gyT + ((long)n * P + p0) * OP + o0;
#pragma unroll
  for (int j = 0; j < 16; ++j)
    if (p0 + j < P) vstore16(r[j], 0, dst + (long)j * OP);
}

// Work-item (c, ob, chunk): c fastest, so consecutive work-items share the chunk's gy rows.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_s2_bwd_w_oc(int C, int O, int OH, int OW, int IH, int IW, int OP, int RPC, int CPI, int N0,
                         __global const float* x, __global const float* gyT, __global float* part) {
  const int c = get_global_id(0), ob = get_global_id(1), lc = get_global_id(2);  // chunk of images N0 ..
  const int ln = lc / CPI, n = N0 + ln, chunk = N0 * CPI + lc;
  const int oy0 = (lc - ln * CPI) * RPC, oy1 = min(OH, oy0 + RPC);
  float16 acc[9][VO];
#pragma unroll
  for (int t = 0; t < 9; ++t)
#pragma unroll
    for (int v = 0; v < VO; ++v) acc[t][v] = (float16)(0.f);
  for (int oy = oy0; oy < oy1; ++oy) {
    __global const float* xr = x + (((long)n * C + c) * IH + 2 * oy) * IW;
    __global const float* g = gyT + (((long)ln * OH + oy) * OW) * OP + ob * 16 * VO;
    int ox = 0;
    // two pixels per step: they share the middle column of their taps (15 broadcasts, not 18; speed
    // ratios against one pixel per step, c64 129^2 / c128 65^2 1.03-1.05, c32 257^2 0.98-1.02); each
    // accumulator still takes the pixels in order, so the sums are the same
    for (; ox + 2 <= OW; ox += 2, xr += 4, g += 2 * OP) {
      float16 ga[VO], gb[VO];
#pragma unroll
      for (int v = 0; v < VO; ++v) ga[v] = vload16(v, g), gb[v] = vload16(v, g + OP);
#pragma unroll
      for (int ky = 0; ky < 3; ++ky) {
        float16 xb[5];
#pragma unroll
        for (int j = 0; j < 5; ++j) xb[j] = (float16)(xr[ky * IW + j]);
#pragma unroll
        for (int kx = 0; kx < 3; ++kx)
#pragma unroll
          for (int v = 0; v < VO; ++v) {
            acc[ky * 3 + kx][v] = fma(xb[kx], ga[v], acc[ky * 3 + kx][v]);
            acc[ky * 3 + kx][v] = fma(xb[kx + 2], gb[v], acc[ky * 3 + kx][v]);
          }
      }
    }
    for (; ox < OW; ++ox, xr += 2, g += OP) {  // an odd row's last pixel
      float16 gv[VO];
#pragma unroll
      for (int v = 0; v < VO; ++v) gv[v] = vload16(v, g);
#pragma unroll
      for (int ky = 0; ky < 3; ++ky)
#pragma unroll
        for (int kx = 0; kx < 3; ++kx) {
          const float16 xb = (float16)(xr[ky * IW + kx]);
#pragma unroll
          for (int v = 0; v < VO; ++v) acc[ky * 3 + kx][v] = fma(xb, gv[v], acc[ky * 3 + kx][v]);
        }
    }
  }
  __global float* pc = part + (long)chunk * O * C * 9 + c * 9;
#pragma unroll
  for (int v = 0; v < VO; ++v) {
    float a[9][16];
#pragma unroll
    for (int t = 0; t < 9; ++t) vstore16(acc[t][v], 0, a[t]);
    for (int j = 0; j < 16; ++j) {
      const int o = ob * 16 * VO + 16 * v + j;
      if (o >= O) break;
#pragma unroll
      for (int t = 0; t < 9; ++t) pc[(long)o * C * 9 + t] = a[t][j];
    }
  }
}
