// Compiled with -ffp-contract=off (see CMakeLists.txt) so the host mirror rounds exactly like
// cl/rng.cl, which disables contraction with a pragma.
#include "host/rng.h"

#include <cmath>
#include <cstring>

#include "host/ops.h"

namespace semm {

namespace {
struct U4 {
  uint32_t x, y, z, w;
};
U4 philox(U4 c, uint32_t k0, uint32_t k1) {
  for (int r = 0; r < 10; ++r) {
    uint64_t p0 = uint64_t(0xD2511F53u) * c.x, p1 = uint64_t(0xCD9E8D57u) * c.z;
    uint32_t lo0 = uint32_t(p0), hi0 = uint32_t(p0 >> 32), lo1 = uint32_t(p1), hi1 = uint32_t(p1 >> 32);
    c = {hi1 ^ c.y ^ k0, lo1, hi0 ^ c.w ^ k1, lo0};
    k0 += 0x9E3779B9u;
    k1 += 0xBB67AE85u;
  }
  return c;
}
float as_float(uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
uint32_t as_uint(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}
float u24(uint32_t x) { return float(x >> 8) * (1.0f / 16777216.0f); }
float ln_poly(float u) {
  int e = int((as_uint(u) >> 23) & 0xff) - 127;
  float m = as_float((as_uint(u) & 0x007fffffu) | 0x3f800000u);
  if (m > 1.41421356f) {
    m = m * 0.5f;
    e += 1;
  }
  float t = m - 1.0f;
  float q = 6.740404066e-02f;
  q = q * t + -1.172752454e-01f; q = q * t + 1.192401061e-01f; q = q * t + -1.239917956e-01f;
  q = q * t + 1.421259101e-01f;  q = q * t + -1.666804389e-01f; q = q * t + 2.000257767e-01f;
  q = q * t + -2.500002361e-01f; q = q * t + 3.333330155e-01f; q = q * t + -4.999999969e-01f;
  q = q * t + 1.000000001e+00f;
  return float(e) * 0.693147181f + t * q;
}
float cos2pi_poly(float u) {
  float r = u > 0.5f ? 1.0f - u : u;
  float s = 1.0f;
  if (r > 0.25f) {
    r = 0.5f - r;
    s = -1.0f;
  }
  float z = r * r;
  float p = 7.536663273e+00f;
  p = p * z + -2.639496090e+01f; p = p * z + 6.024331271e+01f; p = p * z + -8.545678821e+01f;
  p = p * z + 6.493939372e+01f;  p = p * z + -1.973920880e+01f; p = p * z + 1.0f;
  return s * p;
}
}  // namespace

std::vector<float> rng_host(uint64_t seed, uint64_t offset, size_t n, bool normal, float a, float b) {
  std::vector<float> out(n);
  for (size_t i = 0; i < n; ++i) {
    uint64_t blk = uint64_t(i) >> 2;
    int lane = int(i & 3);
    U4 r = philox({uint32_t(blk), uint32_t(blk >> 32), uint32_t(offset), uint32_t(offset >> 32)}, uint32_t(seed),
                  uint32_t(seed >> 32));
    float v;
    if (normal) {
      uint32_t w1 = lane < 2 ? r.x : r.z, w2 = lane < 2 ? r.y : r.w;
      float u1 = float((w1 >> 8) + 1u) * (1.0f / 16777216.0f);
      float u2 = u24(w2);
      if (lane & 1) u2 = u2 < 0.25f ? u2 + 0.75f : u2 - 0.25f;
      v = std::sqrt(-2.0f * ln_poly(u1)) * cos2pi_poly(u2);
      v = v * a + b;
    } else {
      uint32_t w = lane == 0 ? r.x : lane == 1 ? r.y : lane == 2 ? r.z : r.w;
      v = u24(w) * (b - a) + a;
    }
    out[i] = v;
  }
  return out;
}

static Tensor fill(const Shape& shape, uint64_t seed, uint64_t offset, bool normal, float a, float b) {
  Tensor y = Tensor::empty(shape);
  auto& rt = Runtime::get();
  cl_kernel k = rt.kernel("rng", "rng_fill", "-cl-fp32-correctly-rounded-divide-sqrt");
  long n = long(y.numel());
  auto [global, local, chunk] = ops::detail::elementwise_launch(n);
  launch(k, {global}, {local}, n, chunk, unsigned(seed), unsigned(seed >> 32), unsigned(offset),
         unsigned(offset >> 32), int(normal), a, b, y.mem());
  return y;
}

Tensor Rng::normal(const Shape& shape, float mean, float std) { return fill(shape, seed_, offset_++, true, std, mean); }
std::vector<float> Rng::uniform_host(size_t n, float lo, float hi) { return rng_host(seed_, offset_++, n, false, lo, hi); }

Tensor Rng::uniform(const Shape& shape, float lo, float hi) { return fill(shape, seed_, offset_++, false, lo, hi); }

}  // namespace semm
