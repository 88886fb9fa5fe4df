// Streaming (non-temporal) stores for outputs far larger than the caches (included, not built on
// its own). A normal store first reads the line it writes; a streaming store writes the line
// whole and skips the cache, so a pass with one input and one output moves 2 bytes per output
// byte instead of 3. On the 2-core AVX-512 Xeon, x + 1 over 151 MB: 9.9 against 14.5 ms alone,
// 28.3 against 33.0 ms followed by a kernel that reads the result; two inputs: 17.7 against 18.4
// ms; outputs of 2 MB are slower (the reader then misses the cache), hence a threshold on the host
// (Runtime::stream_stores). The host defines SEMM_NT for PoCL CPU devices only; elsewhere the
// macros are plain vector stores and every kernel passes nt = 0.
#ifndef STREAM_STORE_CL
#define STREAM_STORE_CL
#ifdef SEMM_NT
#define NT_STORE16(v, p) __builtin_nontemporal_store((v), (__global float16*)(p))
#if defined(__x86_64__) && defined(__SSE__)
#define NT_FENCE() __builtin_ia32_sfence()  // streaming stores are weakly ordered
#else
#define NT_FENCE() mem_fence(CLK_GLOBAL_MEM_FENCE)
#endif
#else
#define NT_STORE16(v, p) vstore16((v), 0, (p))
#define NT_FENCE()
#endif

// Loads and selects for expressions written once for a float (w = 1) and a float16 (w = 16)
#define LD1(p, s) (p)[s]
#define LD16(p, s) vload16(0, (p) + (s))
#define SEL1(c, a, b) ((c) ? (a) : (b))
#define SEL16(c, a, b) select((float16)(b), (float16)(a), (c))

// Lanes [k0, k1) of v stored at p[k0 .. k1): the parts of a shifted block that no streaming store
// covers (a plain store into a line just written streaming costs a reread of the line: a blur of
// 257-wide rows with whole shifted blocks ran 3.4x slower than with plain stores throughout)
#define ST16_LANES(v, p, k0, k1)                                              \
  {                                                                           \
    float l_[16];                                                             \
    vstore16((v), 0, l_);                                                     \
    for (int k_ = (k0); k_ < (k1); ++k_) (p)[k_] = l_[k_];                    \
  }
// Floats from p to the next line start (0 when p starts one)
#define TO_LINE(p) ((int)((0 - ((ulong)(p) >> 2)) & 15))

// o[s] = F(s, 1) for s in [0, n). With nt, the aligned 16-float vectors (64-byte lines) are F(s,
// 16) stored streaming, the head and tail scalar: the same operations on the same values, so the
// same bits either way. Without nt the plain loop, vectorised by the compiler as before.
#define STREAM_OUT(o, n, nt, F)                                               \
  {                                                                           \
    int s_ = 0;                                                               \
    if (nt) {                                                                 \
      const int h_ = min((int)(n), TO_LINE(o));                               \
      for (; s_ < h_; ++s_) (o)[s_] = F(s_, 1);                               \
      for (; s_ + 16 <= (n); s_ += 16) NT_STORE16(F(s_, 16), (o) + s_);       \
    }                                                                         \
    for (; s_ < (n); ++s_) (o)[s_] = F(s_, 1);                                \
  }

// One 16-float store at p: streaming where nt and p starts a line, plain otherwise
#define ST16(v, p, nt)                                                        \
  {                                                                           \
    if ((nt) && ((ulong)(p)&63) == 0) NT_STORE16((v), (p));                   \
    else vstore16((v), 0, (p));                                               \
  }
#endif
