#include "stream_store.cl"

// Elementwise kernels. Each work-item handles `chunk` consecutive elements: the CPU flavour
// launches few work-items (work-group size 1) with long chunks that LLVM vectorises, the GPU
// flavour one element per work-item in work-groups of 256. Broadcasting is over (N, C, S=H*W).

enum { U_AFFINE = 0, U_CLAMP, U_SQRT, U_RSQRT, U_SQUARE, U_ABS, U_SOFTPLUS, U_SIGMOID, U_SIGN,
       U_INRANGE, U_EXP, U_LOG, U_FILL };

inline float unary_op(int op, float x, float a, float b) {
  switch (op) {
    case U_AFFINE: return x * a + b;
    case U_CLAMP: return fmin(fmax(x, a), b);
    case U_SQRT: return sqrt(x);
    case U_RSQRT: return 1.0f / sqrt(x);
    case U_SQUARE: return x * x;
    case U_ABS: return fabs(x);
    case U_SOFTPLUS: return x > 20.f ? x : log1p(exp(x));  // PyTorch threshold 20
    case U_SIGMOID: return 1.f / (1.f + exp(-x));
    case U_SIGN: return x > 0.f ? 1.f : (x < 0.f ? -1.f : 0.f);
    case U_INRANGE: return (x >= a && x <= b) ? 1.f : 0.f;  // clamp's gradient mask (PyTorch: inclusive)
    case U_EXP: return exp(x);
    case U_LOG: return log(x);
    default: return a;  // U_FILL
  }
}

// nt: streaming stores (cl/stream_store.cl) for the common ops, the rest as before
#define U_AF(s, w) (LD##w(x, s) * a + b)
#define U_SQ(s, w) (LD##w(x, s) * LD##w(x, s))
#define U_CL(s, w) fmin(fmax(LD##w(x, s), a), b)
#define U_AB(s, w) fabs(LD##w(x, s))
__kernel void unary(int op, long n, int chunk, __global const float* x, __global float* y, float a, float b, int nt) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, n);
  if (nt && i0 < i1 && (op == U_AFFINE || op == U_SQUARE || op == U_CLAMP || op == U_ABS)) {
    x += i0, y += i0;
    const int m = (int)(i1 - i0);
    switch (op) {
      case U_AFFINE: STREAM_OUT(y, m, 1, U_AF) break;
      case U_SQUARE: STREAM_OUT(y, m, 1, U_SQ) break;
      case U_CLAMP: STREAM_OUT(y, m, 1, U_CL) break;
      default: STREAM_OUT(y, m, 1, U_AB)
    }
    NT_FENCE();
    return;
  }
  // the common ops get their own loops so each is a plain vectorisable stream
  switch (op) {
    case U_AFFINE: for (long i = i0; i < i1; ++i) y[i] = x[i] * a + b; break;
    case U_FILL: for (long i = i0; i < i1; ++i) y[i] = a; break;
    case U_SQUARE: for (long i = i0; i < i1; ++i) y[i] = x[i] * x[i]; break;
    case U_CLAMP: for (long i = i0; i < i1; ++i) y[i] = fmin(fmax(x[i], a), b); break;
    case U_ABS: for (long i = i0; i < i1; ++i) y[i] = fabs(x[i]); break;  // L1 losses and their gradient
    case U_SIGN: for (long i = i0; i < i1; ++i) y[i] = x[i] > 0.f ? 1.f : (x[i] < 0.f ? -1.f : 0.f); break;
    case U_INRANGE: for (long i = i0; i < i1; ++i) y[i] = (x[i] >= a && x[i] <= b) ? 1.f : 0.f; break;
    case U_SQRT: for (long i = i0; i < i1; ++i) y[i] = sqrt(x[i]); break;
    case U_RSQRT: for (long i = i0; i < i1; ++i) y[i] = 1.0f / sqrt(x[i]); break;
    default: for (long i = i0; i < i1; ++i) y[i] = unary_op(op, x[i], a, b);
  }
}

enum { B_ADD = 0, B_SUB, B_MUL, B_DIV, B_LRELU_GRAD, B_AXPBY };

inline float binary_op(int op, float x, float y, float a, float b) {
  switch (op) {
    case B_ADD: return x + y;
    case B_SUB: return x - y;
    case B_MUL: return x * y;
    case B_DIV: return x / y;
    case B_AXPBY: return a * x + b * y;
    default: return y > 0.f ? x * a : x * b;  // leaky-ReLU backward: x = upstream grad, y = forward output
  }
}

// out (N, C, S) contiguous; operand strides per axis (0 = broadcast).
__kernel void binary(int op, long n, int chunk, int C, int S,
                     __global const float* x, long xsN, long xsC, long xsS,
                     __global const float* y, long ysN, long ysC, long ysS,
                     __global float* out, float a, float b) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, n);
  if (i0 >= i1) return;
  long s = i0 % S, t = i0 / S;
  long c = t % C, nn = t / C;
  for (long i = i0; i < i1; ++i) {
    out[i] = binary_op(op, x[nn * xsN + c * xsC + s * xsS], y[nn * ysN + c * ysC + s * ysS], a, b);
    if (++s == S) {
      s = 0;
      if (++c == C) { c = 0; ++nn; }
    }
  }
}

// y = act((x + noise[n][s]) + bias[c]) with act = leaky ReLU (slope) times gain; x (N, C, S), the
// noise (N or 1, 1, S; batch stride NSN = S or 0) shared by the channels (StyleGAN2's noise
// injection, added in the order the separate add then bias would add).
__kernel void bias_lrelu(long n, int chunk, int C, int S, __global const float* x, __global const float* bias,
                         int has_bias, __global const float* noise, int has_noise, long NSN, float slope,
                         float gain, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, n);
  for (long i = i0; i < i1; ++i) {
    float v = has_noise ? x[i] + noise[i / ((long)C * S) * NSN + i % S] : x[i];
    v = v + (has_bias ? bias[(i / S) % C] : 0.f);
    y[i] = (v > 0.f ? v : v * slope) * gain;
  }
}

// Plane-wise form of `binary` for operands that are full or broadcast whole (N, C) planes:
// each work-item handles planes [p0, p1) of S contiguous elements, so the inner loop is a plain
// vectorisable stream. xs / ys: 1 = the operand is full along S, 0 = one value per plane.
#define BP_ADD(s, w) (LD##w(xp, s) + LD##w(yp, s))
#define BP_SUB(s, w) (LD##w(xp, s) - LD##w(yp, s))
#define BP_MUL(s, w) (LD##w(xp, s) * LD##w(yp, s))
#define BP_AXPBY(s, w) (a * LD##w(xp, s) + b * LD##w(yp, s))
#define BP_DIV(s, w) (LD##w(xp, s) / LD##w(yp, s))
#define BP_LRG(s, w) (LD##w(xp, s) * SEL##w(LD##w(yp, s) > 0.f, a, b))
#define BP_XADD(s, w) (LD##w(xp, s) + v)
#define BP_XMUL(s, w) (LD##w(xp, s) * v)
#define BP_YADD(s, w) (u + LD##w(yp, s))
#define BP_YMUL(s, w) (u * LD##w(yp, s))
__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void binary_planes(int op, long planes, int chunk, int C, int S,
                            __global const float* x, long xsN, long xsC, int xs,
                            __global const float* y, long ysN, long ysC, int ys,
                            __global float* out, float a, float b, int nt) {
  long p0 = (long)get_global_id(0) * chunk;
  long p1 = min(p0 + chunk, planes);
  for (long p = p0; p < p1; ++p) {
    long n = p / C, c = p % C;
    __global const float* xp = x + n * xsN + c * xsC;
    __global const float* yp = y + n * ysN + c * ysC;
    __global float* o = out + p * S;
    if (xs && ys) {
      switch (op) {
        case B_ADD: STREAM_OUT(o, S, nt, BP_ADD) break;
        case B_SUB: STREAM_OUT(o, S, nt, BP_SUB) break;
        case B_MUL: STREAM_OUT(o, S, nt, BP_MUL) break;
        case B_AXPBY: STREAM_OUT(o, S, nt, BP_AXPBY) break;
        case B_DIV: STREAM_OUT(o, S, nt, BP_DIV) break;
        case B_LRELU_GRAD: STREAM_OUT(o, S, nt, BP_LRG) break;
        default: for (int s = 0; s < S; ++s) o[s] = binary_op(op, xp[s], yp[s], a, b);
      }
    } else if (xs) {
      float v = yp[0];
      switch (op) {
        case B_ADD: STREAM_OUT(o, S, nt, BP_XADD) break;
        case B_MUL: STREAM_OUT(o, S, nt, BP_XMUL) break;
        default: for (int s = 0; s < S; ++s) o[s] = binary_op(op, xp[s], v, a, b);
      }
    } else if (ys) {
      float u = xp[0];
      switch (op) {
        case B_ADD: STREAM_OUT(o, S, nt, BP_YADD) break;
        case B_MUL: STREAM_OUT(o, S, nt, BP_YMUL) break;
        default: for (int s = 0; s < S; ++s) o[s] = binary_op(op, u, yp[s], a, b);
      }
    } else {
      float v = binary_op(op, xp[0], yp[0], a, b);
      for (int s = 0; s < S; ++s) o[s] = v;
    }
  }
  if (nt) NT_FENCE();
}

// Plane-wise bias + leaky ReLU: one bias value per (n, c) plane (and the noise as in bias_lrelu).
#define BL_NOISE(s, w) bl_act##w((LD##w(xp, s) + LD##w(np, s)) + bv, slope, gain)
#define BL_PLAIN(s, w) bl_act##w(LD##w(xp, s) + bv, slope, gain)
inline float bl_act1(float v, float slope, float gain) { return (v > 0.f ? v : v * slope) * gain; }
inline float16 bl_act16(float16 v, float slope, float gain) { return select(v * slope, v, v > 0.f) * gain; }
__kernel __attribute__((reqd_work_group_size(1, 1, 1))) void bias_lrelu_planes(long planes, int chunk, int C, int S, __global const float* x,
                                __global const float* bias, int has_bias, __global const float* noise,
                                int has_noise, long NSN, float slope, float gain, __global float* y, int nt) {
  long p0 = (long)get_global_id(0) * chunk;
  long p1 = min(p0 + chunk, planes);
  for (long p = p0; p < p1; ++p) {
    float bv = has_bias ? bias[p % C] : 0.f;
    __global const float* xp = x + p * S;
    __global float* yp = y + p * S;
    if (has_noise) {
      __global const float* np = noise + (p / C) * NSN;
      STREAM_OUT(yp, S, nt, BL_NOISE)
      continue;
    }
    STREAM_OUT(yp, S, nt, BL_PLAIN)
  }
  if (nt) NT_FENCE();
}

// A block copy: rows of `len` floats from src (row pitch sp, first element so) to dst (pitch dp,
// first element dof). Replaces clEnqueueCopyBufferRect, which PoCL 3.1 crashes on for sub-buffers.
// Work-item i handles elements [i*chunk, (i+1)*chunk) of the rows*len block, row by row.
__kernel void copy_rows(long rows, long len, int chunk, __global const float* src, long so, long sp,
                        __global float* dst, long dof, long dp) {
  long e0 = (long)get_global_id(0) * chunk, e1 = min(e0 + chunk, rows * len);
  while (e0 < e1) {
    long r = e0 / len, c0 = e0 - r * len, c1 = min(len, c0 + (e1 - e0));
    __global const float* s = src + so + r * sp;
    __global float* d = dst + dof + r * dp;
    for (long c = c0; c < c1; ++c) d[c] = s[c];
    e0 += c1 - c0;
  }
}
