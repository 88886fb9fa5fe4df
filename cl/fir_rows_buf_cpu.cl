// CPU-shaped separable upfirdn2d on narrow rows (host/ops_layout.cpp picks it), work-group size
// 1, no local memory, no barriers. Build: -DFIR_KH, -DFIR_KW (<= 5), -DFIR_UP, -DFIR_DOWN: up 1
// with down 1 or 2, or up 2 with down 1; the filter is rank 1, kk[ky][kx] = sep[ky] * sep[KH + kx]
// in correlation order.
//
// Per output row, the vertical taps' sums of the input row go to a private row with zero pads,
// so the horizontal taps read vectors of it at any offset and every output, up to the row ends,
// is in a 16-wide block (the last one shifted left to overlap), where the register kernel
// (resample.cl, fir_rows) goes point by point at the row ends. The horizontal pass of a row runs
// one row behind its vertical pass (two private rows), so its unaligned loads do not wait on the
// stores just made. Private row layout (OFF = 16 zeros before the data, zeros after it):
//   down 1 / up 2: v[OFF + ix] = vertical sum at input column ix;
//   down 2:        split by the parity of t = ix + px0 (the column in the padded row): the even
//                  ones at e[OFF + t / 2], the odd ones at o[OFF + t / 2] (e = the row's first
//                  half, o = its second), so output j = sum_k wb[k] (k odd ? o : e)[OFF + j + k / 2]
//                  reads whole vectors, no lane shuffles;
//   up 2:          output ox = sum over kx with u = ox + kx - px0 even of wb[kx] v[OFF + u / 2]:
//                  the even and the odd outputs of a block each read 8-float vectors, interleaved
//                  as they are stored.
// Host limits (so that every read stays in the row): pads 0 .. 16; rows of at most 160 columns
// (down 2: 96).
#include "stream_store.cl"

#define ROW 512
#define OFF 16
// the input row of vertical tap ky for output row oy, or -1 (up 2: the zero rows in between)
#if FIR_UP == 2
#define FIR_IY(ky) ((oy + (ky)-py0) & 1 ? -1 : (oy + (ky)-py0) >> 1)
#else
#define FIR_IY(ky) (oy * FIR_DOWN + (ky)-py0)
#endif

__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void fir_rows_buf(long rows, int chunk,
                                                                          __global const float* x, int H, int W,
                                                                          int px0, int py0, int OH, int OW,
                                                                          __global float* y,
                                                                          __global const float* sep, int nt) {
  const long r0 = (long)get_global_id(0) * chunk, r1 = min(r0 + chunk, rows);
  float wa[FIR_KH], wb[FIR_KW];
#pragma unroll
  for (int i = 0; i < FIR_KH; ++i) wa[i] = sep[i];
#pragma unroll
  for (int i = 0; i < FIR_KW; ++i) wb[i] = sep[FIR_KH + i];
  float rb0[ROW], rb1[ROW];
  for (int i = 0; i < ROW; ++i) rb0[i] = rb1[i] = 0.f;
  for (long r = r0; r <= r1; ++r) {
    if (r < r1) {  // vertical pass of row r
      const int oy = (int)(r % OH);
      __global const float* xp = x + (r / OH) * H * W;
      float* v = (r & 1) ? rb1 : rb0;
      for (int c = 0; W >= 16 && c < W; c += 16) {
        const int cc = min(c, W - 16);
        float16 s = (float16)(0.f);
#pragma unroll
        for (int ky = 0; ky < FIR_KH; ++ky) {
          const int iy = FIR_IY(ky);
          if (iy >= 0 && iy < H) s += wa[ky] * vload16(0, xp + iy * W + cc);
        }
#if FIR_DOWN == 2
        const int t0 = cc + px0;
        float* h0 = v + (t0 & 1 ? ROW / 2 : 0);  // the halves of lanes 0 and 1
        float* h1 = v + (t0 & 1 ? 0 : ROW / 2);
        vstore8(s.even, 0, h0 + OFF + (t0 >> 1));
        vstore8(s.odd, 0, h1 + OFF + ((t0 + 1) >> 1));
#else
        vstore16(s, 0, v + OFF + cc);
#endif
      }
      for (int c = 0; W < 16 && c < W; ++c) {
        float s = 0.f;
#pragma unroll
        for (int ky = 0; ky < FIR_KH; ++ky) {
          const int iy = FIR_IY(ky);
          if (iy >= 0 && iy < H) s += wa[ky] * xp[iy * W + c];
        }
#if FIR_DOWN == 2
        const int t = c + px0;
        v[(t & 1 ? ROW / 2 : 0) + OFF + (t >> 1)] = s;
#else
        v[OFF + c] = s;
#endif
      }
    }
    const long hr = r - 1;  // horizontal pass of the row before
    if (hr < r0 || hr >= r1) continue;
    const float* v = (hr & 1) ? rb1 : rb0;
    __global float* yr = y + hr * OW;
#if FIR_UP == 2
    // 16 outputs from the even ox0: even lanes m = ox0 / 2 + i read v[OFF + m + (kx - px0) / 2]
    // for the kx of their parity, odd lanes v[OFF + m + (kx + 1 - px0) / 2]; the other kx get
    // weight 0 (branch-free, every read in the row)
#define UP2_BLOCK(ox0)                                                                               \
  {                                                                                                  \
    float8 ev = (float8)(0.f), od = (float8)(0.f);                                                   \
    const float* vm = v + OFF + ((ox0) >> 1);                                                        \
    _Pragma("unroll") for (int kx = 0; kx < FIR_KW; ++kx) {                                          \
      const int even = ((kx - px0) & 1) == 0;                                                        \
      ev += (even ? wb[kx] : 0.f) * vload8(0, vm + ((kx - px0) >> 1));                               \
      od += (even ? 0.f : wb[kx]) * vload8(0, vm + ((kx + 1 - px0) >> 1));                           \
    }                                                                                                \
    vstore16(__builtin_shufflevector(ev, od, 0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15), 0, \
             yr + (ox0));                                                                            \
  }
    int ox = 0;
    for (; ox + 16 <= OW; ox += 16) UP2_BLOCK(ox)
    if (ox < OW && OW >= 16) {
      const int e = (OW - 16) & ~1;
      UP2_BLOCK(e)
      ox = e + 16;
    }
    for (; ox < OW; ++ox) {
      float s = 0.f;
#pragma unroll
      for (int kx = 0; kx < FIR_KW; ++kx) {
        const int u = ox + kx - px0;
        if (!(u & 1)) s += wb[kx] * v[OFF + (u >> 1)];
      }
      yr[ox] = s;
    }
#else
    if (OW >= 16) {
      const int a0 = nt ? TO_LINE(yr) : 0;  // streaming: the blocks after the first from a line start
      for (int o = 0; o < OW; o = o == 0 && a0 > 0 ? a0 : o + 16) {
        const int ox = min(o, OW - 16);
        // lanes [k0, k1) are this block's own: the head block stops at a0, a shifted last block
        // starts after what the block before wrote (both only with streaming stores)
        const int k0 = nt ? o - ox : 0, k1 = nt && o == 0 && a0 > 0 ? min(a0, 16) : 16;
        float16 acc = (float16)(0.f);
#pragma unroll
        for (int k = 0; k < FIR_KW; ++k)
#if FIR_DOWN == 2
          acc += wb[k] * vload16(0, v + (k & 1 ? ROW / 2 : 0) + OFF + ox + (k >> 1));
#else
          acc += wb[k] * vload16(0, v + OFF - px0 + ox + k);
#endif
        if (k0 > 0 || k1 < 16) ST16_LANES(acc, yr + ox, k0, k1)
        else ST16(acc, yr + ox, nt)
      }
    } else {
      for (int ox = 0; ox < OW; ++ox) {
        float s = 0.f;
#pragma unroll
        for (int k = 0; k < FIR_KW; ++k)
#if FIR_DOWN == 2
          s += wb[k] * v[(k & 1 ? ROW / 2 : 0) + OFF + ox + (k >> 1)];
#else
          s += wb[k] * v[OFF - px0 + ox + k];
#endif
        yr[ox] = s;
      }
    }
#endif
  }
  if (nt) NT_FENCE();
}
