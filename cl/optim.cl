// Adam, exactly PyTorch's update order:
//   m = b1*m + (1-b1)*g;  v = b2*v + (1-b2)*g*g;
//   p -= (lr / bc1) * m / (sqrt(v) / sqrt(bc2) + eps)
__kernel void adam(long n, int chunk, __global float* p, __global const float* g, __global float* m,
                   __global float* v, float b1, float b2, float step_size, float sqrt_bc2, float eps) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, n);
  for (long i = i0; i < i1; ++i) {
    float gi = g[i];
    float mi = m[i] * b1 + gi * (1.f - b1);
    float vi = v[i] * b2 + gi * gi * (1.f - b2);
    m[i] = mi;
    v[i] = vi;
    p[i] = p[i] - step_size * (mi / (sqrt(vi) / sqrt_bc2 + eps));
  }
}
