// Counter-based RNG (Philox4x32-10): element i of a draw with (seed, offset) depends only on
// (seed, offset, i), so every device and every launch shape gives the same numbers.
// normal() uses only +, -, * (FP_CONTRACT OFF) and a correctly rounded sqrt (the program is built
// with -cl-fp32-correctly-rounded-divide-sqrt), so it is bit-identical across conforming devices;
// host/rng.cpp mirrors it exactly.
#pragma OPENCL FP_CONTRACT OFF

inline uint4 philox(uint4 c, uint2 k) {
  for (int r = 0; r < 10; ++r) {
    uint lo0 = 0xD2511F53u * c.x, hi0 = mul_hi(0xD2511F53u, c.x);
    uint lo1 = 0xCD9E8D57u * c.z, hi1 = mul_hi(0xCD9E8D57u, c.z);
    c = (uint4)(hi1 ^ c.y ^ k.x, lo1, hi0 ^ c.w ^ k.y, lo0);
    k += (uint2)(0x9E3779B9u, 0xBB67AE85u);
  }
  return c;
}

inline float u24(uint x) { return (float)(x >> 8) * (1.0f / 16777216.0f); }

inline float ln_poly(float u) {  // natural log of u in (0, 1]
  int e = (int)((as_uint(u) >> 23) & 0xff) - 127;
  float m = as_float((as_uint(u) & 0x007fffffu) | 0x3f800000u);  // [1, 2)
  if (m > 1.41421356f) { m = m * 0.5f; e += 1; }
  float t = m - 1.0f;
  float q = 6.740404066e-02f;
  q = q * t + -1.172752454e-01f; q = q * t + 1.192401061e-01f; q = q * t + -1.239917956e-01f;
  q = q * t + 1.421259101e-01f;  q = q * t + -1.666804389e-01f; q = q * t + 2.000257767e-01f;
  q = q * t + -2.500002361e-01f; q = q * t + 3.333330155e-01f; q = q * t + -4.999999969e-01f;
  q = q * t + 1.000000001e+00f;
  return (float)e * 0.693147181f + t * q;
}

inline float cos2pi_poly(float u) {  // cos(2*pi*u) for u in [0, 1)
  float r = u > 0.5f ? 1.0f - u : u;  // [0, 0.5]
  float s = 1.0f;
  if (r > 0.25f) { r = 0.5f - r; s = -1.0f; }
  float z = r * r;
  float p = 7.536663273e+00f;
  p = p * z + -2.639496090e+01f; p = p * z + 6.024331271e+01f; p = p * z + -8.545678821e+01f;
  p = p * z + 6.493939372e+01f;  p = p * z + -1.973920880e+01f; p = p * z + 1.0f;
  return s * p;
}

// Element i takes lane i % 4 of the Philox block i / 4: uniforms from the four words, normals
// from the two Box-Muller pairs (x, y) and (z, w) (cosine and sine branch).
inline float draw(uint4 r, int lane, int normal, float a, float b) {
  if (!normal) {
    uint w = lane == 0 ? r.x : lane == 1 ? r.y : lane == 2 ? r.z : r.w;
    return u24(w) * (b - a) + a;  // U[a, b)
  }
  uint w1 = lane < 2 ? r.x : r.z, w2 = lane < 2 ? r.y : r.w;
  float u1 = (float)((w1 >> 8) + 1u) * (1.0f / 16777216.0f);  // (0, 1]
  float u2 = u24(w2);
  if (lane & 1) u2 = u2 < 0.25f ? u2 + 0.75f : u2 - 0.25f;  // sin(2 pi u) = cos(2 pi (u - 1/4))
  float v = sqrt(-2.0f * ln_poly(u1)) * cos2pi_poly(u2);
  return v * a + b;  // mean b, std a
}

// draw() for the lanes of several elements at once: the same operations lane by lane (vector
// arithmetic is exact per lane and FP_CONTRACT is off), so the values are bit-identical.
#define RNG_POLYS(N)                                                                                        \
  inline float##N ln_poly##N(float##N u) {                                                                  \
    int##N e = ((as_int##N(u) >> 23) & 0xff) - 127;                                                         \
    float##N m = as_float##N((as_uint##N(u) & 0x007fffffu) | 0x3f800000u);                                 \
    int##N big = m > 1.41421356f; /* -1 where true */                                                       \
    m = select(m, m * 0.5f, big);                                                                           \
    e = e - big;                                                                                            \
    float##N t = m - 1.0f;                                                                                  \
    float##N q = (float##N)(6.740404066e-02f);                                                              \
    q = q * t + -1.172752454e-01f; q = q * t + 1.192401061e-01f; q = q * t + -1.239917956e-01f;             \
    q = q * t + 1.421259101e-01f;  q = q * t + -1.666804389e-01f; q = q * t + 2.000257767e-01f;             \
    q = q * t + -2.500002361e-01f; q = q * t + 3.333330155e-01f; q = q * t + -4.999999969e-01f;             \
    q = q * t + 1.000000001e+00f;                                                                           \
    return convert_float##N(e) * 0.693147181f + t * q;                                                      \
  }                                                                                                         \
  inline float##N cos2pi_poly##N(float##N u) {                                                              \
    float##N r = select(u, 1.0f - u, u > 0.5f);                                                             \
    int##N flip = r > 0.25f;                                                                                \
    r = select(r, 0.5f - r, flip);                                                                          \
    float##N s = select((float##N)(1.0f), (float##N)(-1.0f), flip);                                         \
    float##N z = r * r;                                                                                     \
    float##N p = (float##N)(7.536663273e+00f);                                                              \
    p = p * z + -2.639496090e+01f; p = p * z + 6.024331271e+01f; p = p * z + -8.545678821e+01f;             \
    p = p * z + 6.493939372e+01f;  p = p * z + -1.973920880e+01f; p = p * z + 1.0f;                         \
    return s * p;                                                                                           \
  }
RNG_POLYS(4)
RNG_POLYS(8)
inline float4 draw4(uint4 r, int normal, float a, float b) {
  if (!normal) return convert_float4(r >> 8) * (1.0f / 16777216.0f) * (b - a) + a;
  uint4 w1 = (uint4)(r.x, r.x, r.z, r.z), w2 = (uint4)(r.y, r.y, r.w, r.w);
  float4 u1 = convert_float4((w1 >> 8) + 1u) * (1.0f / 16777216.0f);
  float4 u2 = convert_float4(w2 >> 8) * (1.0f / 16777216.0f);
  float4 sh = select(u2 - 0.25f, u2 + 0.75f, u2 < 0.25f);
  u2 = (float4)(u2.x, sh.y, u2.z, sh.w);
  float4 v = sqrt(-2.0f * ln_poly4(u1)) * cos2pi_poly4(u2);
  return v * a + b;
}

// Eight Philox blocks at once (block j's words are lane j of x, y, z, w): the same operations
// per lane as philox(), for vector multiplies across the blocks.
inline void philox8(uint8* x, uint8* y, uint8* z, uint8* w, uint2 k) {
  uint8 cx = *x, cy = *y, cz = *z, cw = *w;
  for (int r = 0; r < 10; ++r) {
    uint8 lo0 = 0xD2511F53u * cx, hi0 = mul_hi((uint8)(0xD2511F53u), cx);
    uint8 lo1 = 0xCD9E8D57u * cz, hi1 = mul_hi((uint8)(0xCD9E8D57u), cz);
    cx = hi1 ^ cy ^ k.x, cy = lo1, cz = hi0 ^ cw ^ k.y, cw = lo0;
    k += (uint2)(0x9E3779B9u, 0xBB67AE85u);
  }
  *x = cx, *y = cy, *z = cz, *w = cw;
}
// The 32 elements of blocks bk .. bk + 7 (element 4 j + l = lane l of block j) to y.
inline void draw32(long bk, uint off_lo, uint off_hi, uint2 key, int normal, float a, float b, __global float* y) {
  const long8 bj = (long8)(bk) + (long8)(0, 1, 2, 3, 4, 5, 6, 7);
  uint8 X = convert_uint8(bj & 0xffffffffL), Y = convert_uint8(bj >> 32), Z = (uint8)(off_lo), W = (uint8)(off_hi);
  philox8(&X, &Y, &Z, &W, key);
  float8 l0, l1, l2, l3;  // lane l of each block
#define U24_8(w) (convert_float8((w) >> 8) * (1.0f / 16777216.0f))                   // [0, 1)
#define R8(w) sqrt(-2.0f * ln_poly8(convert_float8(((w) >> 8) + 1u) * (1.0f / 16777216.0f)))  // u1 in (0, 1]
#define SIN_U(u) select((u)-0.25f, (u) + 0.75f, (u) < 0.25f)  // sin(2 pi u) = cos(2 pi (u - 1/4))
  if (!normal) {
    l0 = U24_8(X) * (b - a) + a, l1 = U24_8(Y) * (b - a) + a, l2 = U24_8(Z) * (b - a) + a, l3 = U24_8(W) * (b - a) + a;
  } else {  // lanes 0, 1: the pair (x, y), cosine and sine; lanes 2, 3: (z, w)
    const float8 rx = R8(X), rz = R8(Z), uy = U24_8(Y), uw = U24_8(W);
    l0 = (rx * cos2pi_poly8(uy)) * a + b, l1 = (rx * cos2pi_poly8(SIN_U(uy))) * a + b;
    l2 = (rz * cos2pi_poly8(uw)) * a + b, l3 = (rz * cos2pi_poly8(SIN_U(uw))) * a + b;
  }
  const float16 p01 = __builtin_shufflevector(l0, l1, 0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15);
  const float16 p23 = __builtin_shufflevector(l2, l3, 0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15);
  vstore16(__builtin_shufflevector(p01, p23, 0, 1, 16, 17, 2, 3, 18, 19, 4, 5, 20, 21, 6, 7, 22, 23), 0, y);
  vstore16(__builtin_shufflevector(p01, p23, 8, 9, 24, 25, 10, 11, 26, 27, 12, 13, 28, 29, 14, 15, 30, 31), 0, y + 16);
}

#define DRAW4_AT(i)                                                                                       \
  vstore4(draw4(philox((uint4)((uint)((i) >> 2), (uint)((i) >> 34), off_lo, off_hi), key), normal, a, b), 0, \
          y + (i));

__kernel void rng_fill(long n, int chunk, uint seed_lo, uint seed_hi, uint off_lo, uint off_hi, int normal,
                       float a, float b, __global float* y) {
  long i0 = (long)get_global_id(0) * chunk;
  long i1 = min(i0 + chunk, n);
  const uint2 key = (uint2)(seed_lo, seed_hi);
  long blk = -1;
  uint4 r = (uint4)(0u);
  long i = i0;
  for (; i < i1; ++i) {  // scalar until block-aligned, then whole blocks, then scalar again
    if ((i & 3) == 0 && i + 4 <= i1) {
      // one Philox call and one vector draw per 4 elements up to a multiple of 32, then 8 blocks
      // at a time, then the last whole blocks
      for (; (i & 31) && i + 4 <= i1; i += 4) DRAW4_AT(i)
      for (; i + 32 <= i1; i += 32) draw32(i >> 2, off_lo, off_hi, key, normal, a, b, y + i);
      for (; i + 4 <= i1; i += 4) DRAW4_AT(i)
      if (i == i1) break;
    }
    if ((i >> 2) != blk) {
      blk = i >> 2;
      r = philox((uint4)((uint)blk, (uint)(blk >> 32), off_lo, off_hi), key);
    }
    y[i] = draw(r, (int)(i & 3), normal, a, b);
  }
}
