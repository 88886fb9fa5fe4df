#include "stream_store.cl"

// Sum of x (N, C, S) over the flagged axes into out (oN, oC, oS). Work-item (o, p) sums part p of
// the R reduced elements of output o (P parts; the host then sums the parts). Gather form,
// fixed order (deterministic), Kahan-compensated.
__kernel void reduce_sum(long O, long P, long R, int N, int C, int S, int rn, int rc, int rs, int oC, int oS,
                         __global const float* x, __global float* out) {
  long gid = get_global_id(0);
  if (gid >= O * P) return;
  long o = gid / P, p = gid % P;
  int os = (int)(o % oS), oc = (int)((o / oS) % oC), on = (int)(o / ((long)oS * oC));
  int RS = rs ? S : 1, RC = rc ? C : 1;
  long r0 = p * R / P, r1 = (p + 1) * R / P;
  int as = (int)(r0 % RS), ac = (int)((r0 / RS) % RC), an = (int)(r0 / ((long)RS * RC));
  float sum = 0.f, comp = 0.f;
  for (long r = r0; r < r1; ++r) {
    int n = rn ? an : on, c = rc ? ac : oc, s = rs ? as : os;
    float v = x[((long)n * C + c) * S + s] - comp;
    float t = sum + v;
    comp = (t - sum) - v;
    sum = t;
    if (++as == RS) {
      as = 0;
      if (++ac == RC) { ac = 0; ++an; }
    }
  }
  out[gid] = sum;
}

// CPU-shaped variants (work-group size 1), same contract as reduce_sum, 16 Kahan lanes each.
// Lanes are combined in a fixed order, so the result is deterministic (though not bit-equal to
// reduce_sum's single chain).
#define KAHAN16(sum, comp, v)     \
  {                               \
    float16 y_ = (v) - comp;      \
    float16 t_ = sum + y_;        \
    comp = (t_ - sum) - y_;       \
    sum = t_;                     \
  }
float lanes_total(float16 s, float tail) {
  float8 a = s.lo + s.hi;
  float4 b = a.lo + a.hi;
  float2 c = b.lo + b.hi;
  return (c.x + c.y) + tail;
}

// rs == 1: output o = (on, oc) sums RUNS = (rn ? N : 1) * (rc ? C : 1) contiguous runs of S
// floats; part p of P covers flattened reduced indices [p*R/P, (p+1)*R/P), R = RUNS * S.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void reduce_sum_runs(long P, long R, int N, int C, int S, int rn, int rc, int oC, __global const float* x,
                     __global float* out) {
  const long gid = get_global_id(0);
  const long o = gid / P, p = gid % P;
  const int oc = (int)(o % oC), on = (int)(o / oC);
  const int RC = rc ? C : 1;
  long r = p * R / P;
  const long r1 = (p + 1) * R / P;
  float16 sum = (float16)(0.f), comp = (float16)(0.f);
  float ts = 0.f, tc = 0.f;
  while (r < r1) {
    const long q = r / S;
    const int s = (int)(r % S);
    const int len = (int)min((long)(S - s), r1 - r);
    const int n = rn ? (int)(q / RC) : on, c = rc ? (int)(q % RC) : oc;
    __global const float* src = x + ((long)n * C + c) * S + s;
    int j = 0;
    for (; j + 16 <= len; j += 16) KAHAN16(sum, comp, vload16(0, src + j));
    for (; j < len; ++j) {
      float y = src[j] - tc, t = ts + y;
      tc = (t - ts) - y;
      ts = t;
    }
    r += len;
  }
  out[gid] = lanes_total(sum, ts);
}

// rs == 0, S >= 16: work-item (b, p) computes the 16 outputs s0 .. s0+15 of row b = (on, oc)
// (fewer at the end of the row) over part p of the R = (rn ? N : 1) * (rc ? C : 1) reduced
// (n, c) pairs; out is (O, P) as in reduce_sum.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void reduce_sum_cols(long P, long R, int N, int C, int S, int rn, int rc, int oC, __global const float* x,
                     __global float* out) {
  const int nsb = (S + 15) / 16;
  const long gid = get_global_id(0);
  const long blk = gid / P, p = gid % P;
  const int s0 = (int)(blk % nsb) * 16;
  const long row = blk / nsb;
  const int oc = (int)(row % oC), on = (int)(row / oC);
  const int RC = rc ? C : 1;
  const long q0 = p * R / P, q1 = (p + 1) * R / P;
  const int full = s0 + 16 <= S;
  float16 sum = (float16)(0.f), comp = (float16)(0.f);
  for (long q = q0; q < q1; ++q) {
    const int n = rn ? (int)(q / RC) : on, c = rc ? (int)(q % RC) : oc;
    __global const float* src = x + ((long)n * C + c) * S + s0;
    float16 v;
    if (full) {
      v = vload16(0, src);
    } else {
      float t[16];
      for (int j = 0; j < 16; ++j) t[j] = s0 + j < S ? src[j] : 0.f;
      v = vload16(0, t);
    }
    KAHAN16(sum, comp, v);
  }
  float t[16];
  vstore16(sum, 0, t);
  const long obase = row * S + s0;
  for (int j = 0; j < 16 && s0 + j < S; ++j) out[(obase + j) * P + p] = t[j];
}

// Leaky-ReLU backward fused with its per-plane sums (the bias gradient's first step): for planes
// p of S floats, gp = g * (y > 0 ? a : b) (as binary_planes' B_LRELU_GRAD) and ps[p] = the sum of
// gp over the plane, in 16 Kahan lanes as reduce_sum_runs.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void lrelu_grad_plane_sums(long planes, int chunk, int S, __global const float* g, __global const float* y, float a,
                           float b, __global float* gp, __global float* ps, int nt) {
  const long p0 = (long)get_global_id(0) * chunk, p1 = min(p0 + chunk, planes);
  for (long p = p0; p < p1; ++p) {
    __global const float* gs = g + p * S;
    __global const float* ys = y + p * S;
    __global float* os = gp + p * S;
    // streaming stores where the plane starts a line (the Kahan lanes follow the plane's start)
    const bool ntp = nt && ((ulong)os & 63) == 0;
    float16 sum = (float16)(0.f), comp = (float16)(0.f);
    float ts = 0.f, tc = 0.f;
    int s = 0;
    for (; s + 16 <= S; s += 16) {
      const float16 o = vload16(0, gs + s) * select((float16)(b), (float16)(a), vload16(0, ys + s) > 0.f);
      if (ntp) NT_STORE16(o, os + s);
      else vstore16(o, 0, os + s);
      KAHAN16(sum, comp, o);
    }
    for (; s < S; ++s) {
      const float o = gs[s] * (ys[s] > 0.f ? a : b);
      os[s] = o;
      const float v = o - tc, t = ts + v;
      tc = (t - ts) - v;
      ts = t;
    }
    ps[p] = lanes_total(sum, ts);
  }
  if (nt) NT_FENCE();
}

// ps[p] = the sum over plane p of a * b (planes of S floats; each product rounded as binary_planes'
// B_MUL rounds it), 16 Kahan lanes as reduce_sum_runs: the gradient of a per-plane factor.
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void mul_plane_sums(long planes, int chunk, int S, __global const float* a, __global const float* b,
                    __global float* ps) {
  const long p0 = (long)get_global_id(0) * chunk, p1 = min(p0 + chunk, planes);
  for (long p = p0; p < p1; ++p) {
    __global const float* as = a + p * S;
    __global const float* bs = b + p * S;
    float16 sum = (float16)(0.f), comp = (float16)(0.f);
    float ts = 0.f, tc = 0.f;
    int s = 0;
    for (; s + 16 <= S; s += 16) KAHAN16(sum, comp, vload16(0, as + s) * vload16(0, bs + s));
    for (; s < S; ++s) {
      const float v = as[s] * bs[s] - tc, t = ts + v;
      tc = (t - ts) - v;
      ts = t;
    }
    ps[p] = lanes_total(sum, ts);
  }
}
