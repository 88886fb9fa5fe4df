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
