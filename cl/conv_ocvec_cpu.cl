// CPU-shaped 3x3 convolution vectorised along out channels, for small images (stride 1) and
// stride 2: the shape of the GEMM micro-kernel (cl/gemm_cpu.cl) with A read in place from the
// input. The direct kernel (cl/conv_direct_cpu.cl) runs 16-pixel vectors along the flattened
// bordered rows, so on 8 x 8 images a third of its lanes are border or padding, and at stride 2
// it needs the input split into phases; here every lane is an out channel and every broadcast
// a real pixel.
//
// Work-item: RP output pixels (consecutive in the OH x W output, within one row when RP <= W,
// whole rows when RP > W) x 16*VN out channels, RP*VN float16 accumulators. Per in channel and
// tap: VN vector loads of packed weights, RP broadcasts of input pixels, RP*VN FMAs.
//   xp:  input planes (plane stride XS, row stride SW) that need no border: stride 1 reads the
//        zero-bordered copy (host bordered(), SW = W + 2), stride 2 the input of a pad-0
//        convolution itself (SW = its width); output pixel (oy, ox) reads from S*oy, S*ox on,
//   wp:  weights packed by pack_w_oc, wp[ob][ci][t][j] = wt(ob*16VN + j, ci, t) (0 past OUTC),
//   y:   (N, OUTC, OH, W).
// Builds: -DRP -DVN -DW (output width) -DS (stride) -DSW, so every pixel offset is a constant
// (a build per layer width; SW as an argument measured 6-9 % slower at c512 8^2); -DPFX=<columns>
// prefetches the input ahead (host/conv_direct_cpu.cpp says where).
#ifndef RP
#define RP 8
#endif
#ifndef VN
#define VN 2
#endif
#ifndef W
#define W 8
#endif
#ifndef S
#define S 1
#endif
#ifndef SW
#define SW (W + 2)
#endif
#define OBW (16 * VN)
// input offset of pixel r of a tile (relative to the tile's first pixel)
#define POFF(r) (RP <= W ? S * (r) : ((r) / W) * S * SW + S * ((r) % W))

// acc[r][v] += the 9 taps of one in channel: weights wq[t][16VN], inputs xs (a macro: PoCL keeps
// arrays passed to a function in memory)
#define OC_TAPS(acc, xs, wq)                                                          \
  _Pragma("unroll") for (int ky = 0; ky < 3; ++ky)                                    \
  _Pragma("unroll") for (int kx = 0; kx < 3; ++kx) {                                  \
    float16 wv[VN];                                                                   \
    _Pragma("unroll") for (int v = 0; v < VN; ++v) wv[v] = vload16(v, (wq) + (ky * 3 + kx) * OBW); \
    _Pragma("unroll") for (int r = 0; r < RP; ++r) {                                  \
      const float16 xb = (float16)((xs)[POFF(r) + ky * SW + kx]);                     \
      _Pragma("unroll") for (int v = 0; v < VN; ++v) acc[r][v] = fma(xb, wv[v], acc[r][v]); \
    }                                                                                 \
  }

#include "transpose16_cpu.cl"

// wp[ob][k][j] = wt(ob*16VN + j, ci, t), k = ci*9 + t (0 past OUTC), from
// flip 0: the forward weight (OUTC, INC, 3, 3), wt(oc, ci, t) = w[oc][ci][t]: work-item (kb, ob)
//         moves 16 k's of 16 out channels at a time as a 16 x 16 transpose (INC a multiple of
//         16; else one element at a time); k blocks fastest, so the rows are read in sequence;
// flip 1: w is (INC, OUTC, 3, 3) read transposed and flipped (backward data), wt = w[ci][oc][8-t]:
//         work-item (ob, ci), reads of 16VN*9 contiguous floats.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void pack_w_oc(int INC, int OUTC, int flip, __global const float* w, __global float* wp) {
  const int ob = get_global_id(flip ? 0 : 1), K = INC * 9;
  __global float* o = wp + (long)ob * K * OBW;
  if (!flip) {
    const int k0 = get_global_id(0) * 16;
    if (k0 >= K) return;
#pragma unroll
    for (int v = 0; v < VN; ++v) {
      const int oc0 = ob * OBW + 16 * v;
      if (K % 16 == 0 && oc0 + 16 <= OUTC) {
        float16 r[16];
#pragma unroll
        for (int i = 0; i < 16; ++i) r[i] = vload16(0, w + (long)(oc0 + i) * K + k0);
        transpose16(r);
#pragma unroll
        for (int i = 0; i < 16; ++i) vstore16(r[i], 0, o + (long)(k0 + i) * OBW + 16 * v);
      } else {
        for (int i = 0; i < 16 && k0 + i < K; ++i)
          for (int j = 0; j < 16; ++j)
            o[(long)(k0 + i) * OBW + 16 * v + j] = oc0 + j < OUTC ? w[(long)(oc0 + j) * K + k0 + i] : 0.f;
      }
    }
    return;
  }
  const int ci = get_global_id(1);
  if (ci >= INC) return;
  // tap-major, so the stores run along the packed rows: against out-channel-major (2-core
  // AVX-512 Xeon, bwd data speed ratios) c512 8^2 batch 1 / 4 1.20 / 1.07, c256 16^2 1.05; the
  // packing itself 0.89 -> 0.45 ms per call at c512
#pragma unroll
  for (int t = 0; t < 9; ++t)
    for (int j = 0; j < OBW; ++j) {
      const int oc = ob * OBW + j;
      o[(ci * 9 + t) * OBW + j] = oc < OUTC ? w[((long)ci * OUTC + oc) * 9 + 8 - t] : 0.f;
    }
}

// Work-item (pixel tile, ob, n): tiles fastest, so consecutive work-items share the block's
// weights (INC x 9 x 16VN floats) in cache.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_oc(int INC, int OUTC, int H, int XS, __global const float* xp, __global const float* wp,
                __global float* y) {
  const int tile = get_global_id(0), ob = get_global_id(1), n = get_global_id(2);
  const int p0 = tile * RP, oy0 = p0 / W, ox0 = p0 - oy0 * W;
  __global const float* xs = xp + (long)n * INC * XS + S * (oy0 * SW + ox0);
  __global const float* wq = wp + (long)ob * INC * 9 * OBW;
  float16 acc[RP][VN];
#pragma unroll
  for (int r = 0; r < RP; ++r)
#pragma unroll
    for (int v = 0; v < VN; ++v) acc[r][v] = (float16)(0.f);
  for (int ci = 0; ci < INC; ++ci) {
#ifdef PFX
    // stride-2 inputs: each of the INC x 3 row streams moves on a line every two tiles, more
    // streams than the hardware prefetchers follow; fetch the lines of a tile PFX columns ahead
#pragma unroll
    for (int ky = 0; ky < 3; ++ky) __builtin_prefetch(xs + ky * SW + PFX, 0, 3);
#endif
    OC_TAPS(acc, xs, wq)
    xs += XS;
    wq += 9 * OBW;
  }
  // the tile's RP pixels are consecutive in each output plane: one RP-float run per out channel
  __global float* yn = y + (long)n * OUTC * H * W + p0;
#pragma unroll
  for (int v = 0; v < VN; ++v) {
    float t[RP][16];
#pragma unroll
    for (int r = 0; r < RP; ++r) vstore16(acc[r][v], 0, t[r]);
    for (int j = 0; j < 16; ++j) {
      const int oc = ob * OBW + 16 * v + j;
      if (oc >= OUTC) break;
      __global float* yo = yn + (long)oc * H * W;
#pragma unroll
      for (int r = 0; r < RP; ++r) yo[r] = t[r][j];
    }
  }
}

// Small images (-DNT = OH x W / RP tiles, a whole output plane per work-item): work-item (ob, n)
// runs the in channels in chunks of CIB, each chunk over every tile, the tiles' accumulators kept
// in private memory between chunks. The chunk's weights (CIB x 9 x 16VN floats) stay in L1
// across the tiles, where conv3x3_oc streams a block's whole weights (INC x 9 x 16VN) per tile.
// Each lane sums the same products in the same order as conv3x3_oc, so the results are equal.
#ifdef NT
#ifndef CIB
#define CIB 8
#endif
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3_oc_img(int INC, int OUTC, int H, int XS, __global const float* xp, __global const float* wp,
                    __global float* y) {
  const int ob = get_global_id(0), n = get_global_id(1);
  float16 accs[NT][RP][VN];
  for (int c0 = 0; c0 < INC; c0 += CIB) {
    const int c1 = min(INC, c0 + CIB);
    for (int tile = 0; tile < NT; ++tile) {
      const int p0 = tile * RP, oy0 = p0 / W, ox0 = p0 - oy0 * W;
      __global const float* xs = xp + ((long)n * INC + c0) * XS + S * (oy0 * SW + ox0);
      __global const float* wq = wp + ((long)ob * INC + c0) * 9 * OBW;
      float16 acc[RP][VN];
#pragma unroll
      for (int r = 0; r < RP; ++r)
#pragma unroll
        for (int v = 0; v < VN; ++v) acc[r][v] = c0 == 0 ? (float16)(0.f) : accs[tile][r][v];
      for (int ci = c0; ci < c1; ++ci) {
        OC_TAPS(acc, xs, wq)
        xs += XS;
        wq += 9 * OBW;
      }
#pragma unroll
      for (int r = 0; r < RP; ++r)
#pragma unroll
        for (int v = 0; v < VN; ++v) accs[tile][r][v] = acc[r][v];
    }
  }
  __global float* yn = y + (long)n * OUTC * H * W;
  for (int tile = 0; tile < NT; ++tile) {
#pragma unroll
    for (int v = 0; v < VN; ++v) {
      float t[RP][16];
#pragma unroll
      for (int r = 0; r < RP; ++r) vstore16(accs[tile][r][v], 0, t[r]);
      for (int j = 0; j < 16; ++j) {
        const int oc = ob * OBW + 16 * v + j;
        if (oc >= OUTC) break;
        __global float* yo = yn + (long)oc * H * W + tile * RP;
#pragma unroll
        for (int r = 0; r < RP; ++r) yo[r] = t[r][j];
      }
    }
  }
}
#endif

// Input gradient of a stride-2, pad-0 3x3 convolution (the transposed convolution; G's
// upsampling layers run the same), out channels in the lanes: gx[n][c][iy][ix] = sum over o and
// the taps with iy = 2 oy + ky, ix = 2 ox + kx of w[o][c][ky][kx] gy[n][o][oy][ox]. A row iy
// takes ky in {0, 2} when even and ky = 1 when odd; in a tile of RP pixels from an even ix0, the
// even pixels take kx in {0, 2} and the odd ones kx = 1, so each tile reads RP/2 + 1 values of
// each of its 1 or 2 rows of gy per channel.
//   gyb: gy zero-bordered by 1 (host bordered(): rows of SW = OW + 2, plane stride XS; the
//        border stands for oy or ox = -1 and OH or OW), read up to RP/2 columns past the tile;
//   wp:  pack_w_oc with flip 1 (in channels o, out channels c): slot 8 - t holds tap t;
//   gx:  (N, C, IH, IW), tiles of RP pixels along rows (the last one of a row masked), TPW
//        consecutive tiles of a row per work-item.
#define WTAP(ky, kx) (wq + (8 - ((ky)*3 + (kx))) * OBW)
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void conv3x3t_s2_oc(int C, int O, int IH, int IW, int XS, int TPW, __global const float* gyb,
                    __global const float* wp, __global float* gx) {
  const int tpr = (IW + RP - 1) / RP, ngr = (tpr + TPW - 1) / TPW;
  const int gid = get_global_id(0), cb = get_global_id(1), n = get_global_id(2);
  const int iy = gid / ngr, tb = (gid - iy * ngr) * TPW, te = min(tpr, tb + TPW);
  for (int tile = tb; tile < te; ++tile) {
    const int ix0 = tile * RP;
    __global const float* base = gyb + (long)n * O * XS + ix0 / 2 + 1;  // column of ox = ix0 / 2
    __global const float* wq = wp + (long)cb * O * 9 * OBW;
    float16 acc[RP][VN];
#pragma unroll
    for (int r = 0; r < RP; ++r)
#pragma unroll
      for (int v = 0; v < VN; ++v) acc[r][v] = (float16)(0.f);
    if (iy & 1) {
      __global const float* rc = base + ((iy - 1) / 2 + 1) * SW;
      for (int o = 0; o < O; ++o) {
        float16 w0[VN], w1[VN], w2[VN];
#pragma unroll
        for (int v = 0; v < VN; ++v)
          w0[v] = vload16(v, WTAP(1, 0)), w1[v] = vload16(v, WTAP(1, 1)), w2[v] = vload16(v, WTAP(1, 2));
#pragma unroll
        for (int m = 0; m < RP / 2; ++m) {
          const float16 g0 = (float16)(rc[m]), gm = (float16)(rc[m - 1]);
#pragma unroll
          for (int v = 0; v < VN; ++v) {
            acc[2 * m][v] = fma(w0[v], g0, fma(w2[v], gm, acc[2 * m][v]));
            acc[2 * m + 1][v] = fma(w1[v], g0, acc[2 * m + 1][v]);
          }
        }
        rc += XS;
        wq += 9 * OBW;
      }
    } else {
      __global const float* ra = base + (iy / 2 + 1) * SW;  // ky = 0
      __global const float* rb = base + (iy / 2) * SW;      // ky = 2
      for (int o = 0; o < O; ++o) {
        float16 a0[VN], a1[VN], a2[VN], b0[VN], b1[VN], b2[VN];
#pragma unroll
        for (int v = 0; v < VN; ++v) {
          a0[v] = vload16(v, WTAP(0, 0)), a1[v] = vload16(v, WTAP(0, 1)), a2[v] = vload16(v, WTAP(0, 2));
          b0[v] = vload16(v, WTAP(2, 0)), b1[v] = vload16(v, WTAP(2, 1)), b2[v] = vload16(v, WTAP(2, 2));
        }
#pragma unroll
        for (int m = 0; m < RP / 2; ++m) {
          const float16 ga = (float16)(ra[m]), gam = (float16)(ra[m - 1]);
          const float16 gb = (float16)(rb[m]), gbm = (float16)(rb[m - 1]);
#pragma unroll
          for (int v = 0; v < VN; ++v) {
            acc[2 * m][v] = fma(a0[v], ga, fma(a2[v], gam, fma(b0[v], gb, fma(b2[v], gbm, acc[2 * m][v]))));
            acc[2 * m + 1][v] = fma(a1[v], ga, fma(b1[v], gb, acc[2 * m + 1][v]));
          }
        }
        ra += XS;
        rb += XS;
        wq += 9 * OBW;
      }
    }
    // one run of up to RP pixels per out channel (as in conv3x3_oc; one macro for both stores
    // compiled this kernel slower: c64 -> 128 129^2 159-189 vs 199-212 GFLOP/s)
    __global float* gn = gx + ((long)n * C * IH + iy) * IW + ix0;
    const int rn = min(RP, IW - ix0);
#pragma unroll
    for (int v = 0; v < VN; ++v) {
      float t[RP][16];
#pragma unroll
      for (int r = 0; r < RP; ++r) vstore16(acc[r][v], 0, t[r]);
      for (int j = 0; j < 16; ++j) {
        const int c = cb * OBW + 16 * v + j;
        if (c >= C) break;
        __global float* go = gn + (long)c * IH * IW;
        if (rn == RP) {
#pragma unroll
          for (int r = 0; r < RP; ++r) go[r] = t[r][j];
        } else {
          for (int r = 0; r < rn; ++r) go[r] = t[r][j];
        }
      }
    }
  }
}
