// Kernel benchmark: CPU-shaped GEMM and 3x3 convolutions (forward, backward-data,
// backward-weight) on the OpenCL device, beside an OpenBLAS reference on the host (sgemm; for
// convolutions im2col/col2im + sgemm), same machine, same run.
//
//   bench_kernels [--quick] [--no-ref] [--only=<substring>]
//
// One machine-readable line per case:
//   BENCH case=<name> unit=GFLOP/s ours=<v> ref=<v|none> speedup=<ours/ref|none>
// Timing: warm-up launch (excludes the PoCL compile), then repeated enqueues waited for once
// with Runtime::finish(); best of several trials (SEMM_BENCH_TRIALS=n: best of n single calls).
// Ours, the reference and the _direct variant of a case take turns trial by trial, so drift in
// the machine's speed within a run does not bias their ratio.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "host/autograd.h"
#include "host/conv_raw.h"
#include "host/ops.h"
#include "host/gemm.h"
#include "host/rng.h"
#include "host/runtime.h"

#ifdef SEMM_HAVE_BLAS
#include <cblas.h>
#endif

using namespace semm;

namespace {

using Clock = std::chrono::steady_clock;
bool g_quick = false;
bool g_no_ref = false;  // --no-ref: skip the OpenBLAS reference
std::string g_only;     // --only=<substring>: run only matching cases
int g_shape[3] = {0, 0, 0};  // --gemm=M,N,K: run one GEMM of that shape only
bool selected(const std::string& name) { return g_only.empty() || name.find(g_only) != std::string::npos; }

double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

// Best seconds per call of each of several functions over several trials, the functions taking
// turns trial by trial, so that a machine whose speed drifts within a run (shared hosts: 2x
// swings over seconds) slows all of them alike and their ratios hold. Each trial repeats a
// function until it has run for at least min_trial_s, then calls its sync once.
struct Timed {
  std::function<void()> fn, sync;
};
std::vector<double> time_best(const std::vector<Timed>& fns) {
  // SEMM_BENCH_TRIALS=n: n single-call trials instead (the fastest one counts), steadier on a
  // machine whose speed drifts within a run
  const char* single = std::getenv("SEMM_BENCH_TRIALS");
  const int trials = single ? std::max(1, std::atoi(single)) : g_quick ? 2 : 4;
  const double min_trial_s = single ? 0.0 : g_quick ? 0.15 : 0.4;
  std::vector<double> best(fns.size());
  std::vector<int> reps(fns.size());
  for (size_t i = 0; i < fns.size(); ++i) {
    fns[i].fn();  // warm-up: compile, pool allocations, first touch
    fns[i].sync();
    const double t0 = now_s();  // the cost of one call
    fns[i].fn();
    fns[i].sync();
    best[i] = std::max(1e-6, now_s() - t0);
    reps[i] = std::max(1, int(min_trial_s / best[i]));
  }
  for (int t = 0; t < trials; ++t)
    for (size_t i = 0; i < fns.size(); ++i) {
      const double t0 = now_s();
      for (int r = 0; r < reps[i]; ++r) fns[i].fn();
      fns[i].sync();
      best[i] = std::min(best[i], (now_s() - t0) / reps[i]);
    }
  return best;
}
double time_best(const std::function<void()>& fn, const std::function<void()>& sync) {
  return time_best({{fn, sync}})[0];
}

void dev_sync() { Runtime::get().finish(); }
void host_sync() {}

BufferPtr upload_random(size_t n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> h(n);
  for (auto& x : h) x = u(g);
  auto& rt = Runtime::get();
  BufferPtr b = rt.alloc(n * sizeof(float));
  cl_check(clEnqueueWriteBuffer(rt.queue(), b->mem(), CL_TRUE, 0, n * sizeof(float), h.data(), 0, nullptr, nullptr),
           "clEnqueueWriteBuffer");
  return b;
}
std::vector<float> host_random(size_t n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> h(n);
  for (auto& x : h) x = u(g);
  return h;
}

void report(const std::string& name, double ours, double ref) {
  char rs[32] = "none", sp[32] = "none";
  if (ref > 0) {
    std::snprintf(rs, sizeof rs, "%.1f", ref);
    std::snprintf(sp, sizeof sp, "%.3f", ours / ref);
  }
  std::printf("%-36s %9.1f %9s %8s\n", name.c_str(), ours, rs, sp);
  std::printf("BENCH case=%s unit=GFLOP/s ours=%.1f ref=%s speedup=%s\n", name.c_str(), ours, rs, sp);
  std::fflush(stdout);
}

// ---------------------------------------------------------------- memory-bound kernels
// GB/s moved (every operand and the output once); ref = a device buffer copy of the same bytes
// (the streaming ceiling), speedup = ours / copy.
void report_stream(const std::string& name, double bytes, const std::function<void()>& fn) {
  auto& rt = Runtime::get();
  double t = time_best(fn, dev_sync);
  BufferPtr a = rt.alloc(size_t(bytes / 2)), b = rt.alloc(size_t(bytes / 2));
  double tc = time_best(
      [&] {
        cl_check(clEnqueueCopyBuffer(rt.queue(), a->mem(), b->mem(), 0, 0, size_t(bytes / 2), 0, nullptr, nullptr),
                 "clEnqueueCopyBuffer");
      },
      dev_sync);
  char rs[32], sp[32];
  std::snprintf(rs, sizeof rs, "%.1f", bytes / tc * 1e-9);
  std::snprintf(sp, sizeof sp, "%.3f", tc / t);
  std::printf("%-36s %9.1f %9s %8s   (GB/s; ref = buffer copy)\n", name.c_str(), bytes / t * 1e-9, rs, sp);
  std::printf("BENCH case=%s unit=GB/s ours=%.1f ref=%s speedup=%s\n", name.c_str(), bytes / t * 1e-9, rs, sp);
  std::fflush(stdout);
}

// the counter-based RNG's normal draws (G's noise inputs, D's augmentation): 4M floats written,
// against a copy of 4M floats (bytes counted as for the copy: read + write)
void bench_rng() {
  if (!selected("rng_normal_4m")) return;
  NoGrad ng;
  Rng rng(3);
  const int64_t n = int64_t(1) << 22;
  Tensor y = rng.normal({n});
  report_stream("rng_normal_4m", 2.0 * double(n) * sizeof(float), [&] { y = rng.normal({n}); });
}

// upfirdn2d with the 4x4 [1,3,3,1] blur at the SEMM shapes
void bench_fir(const std::string& name, int NC, int H, int up, int down, int p0, int p1) {
  if (!selected(name)) return;
  std::vector<float> k1 = {1, 3, 3, 1}, k(16);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) k[size_t(i * 4 + j)] = k1[size_t(i)] * k1[size_t(j)] / 64.f * float(up * up);
  NoGrad ng;
  Tensor x = Tensor::from_host(host_random(size_t(NC) * H * H, 7), {1, NC, H, H});
  Tensor y = ops::upfirdn2d(x, k, 4, 4, up, down, p0, p1, p0, p1);
  report_stream(name, double(x.numel() + y.numel()) * sizeof(float),
                [&] { y = ops::upfirdn2d(x, k, 4, 4, up, down, p0, p1, p0, p1); });
}

// elementwise ops on (4, C, H, W) activations: a sum of two maps, the leaky-ReLU backward (mask
// multiply), a per-(n, c) scale (modulation), bias + leaky ReLU, bilinear x2
void bench_elementwise(int C, int H) {
  NoGrad ng;
  const std::string sh = "_c" + std::to_string(C) + "_" + std::to_string(H);
  Tensor a = Tensor::from_host(host_random(size_t(4) * C * H * H, 3), {4, C, H, H});
  Tensor b = Tensor::from_host(host_random(size_t(4) * C * H * H, 4), {4, C, H, H});
  Tensor s = Tensor::from_host(host_random(size_t(4) * C, 5), {4, C, 1, 1});
  Tensor bias = Tensor::from_host(host_random(size_t(C), 6), {C});
  const double n = double(a.numel()) * sizeof(float);
  Tensor y;
  if (selected("ew_add" + sh)) report_stream("ew_add" + sh, 3 * n, [&] { y = ops::add(a, b); });
  if (selected("ew_lrelu_grad" + sh))
    report_stream("ew_lrelu_grad" + sh, 3 * n, [&] { y = ops::lrelu_backward(a, b, 0.2f, std::sqrt(2.f)); });
  if (selected("ew_scale_planes" + sh)) report_stream("ew_scale_planes" + sh, 2 * n, [&] { y = ops::mul(a, s); });
  if (selected("ew_bias_lrelu" + sh))
    report_stream("ew_bias_lrelu" + sh, 2 * n, [&] { y = ops::bias_lrelu(a, bias, 0.2f, std::sqrt(2.f)); });
  if (selected("ew_scale" + sh)) report_stream("ew_scale" + sh, 2 * n, [&] { y = ops::scale(a, 0.5f); });
  if (selected("ew_abs" + sh)) report_stream("ew_abs" + sh, 2 * n, [&] { y = ops::abs(a); });
  if (selected("ew_narrow_c" + sh))
    report_stream("ew_narrow_c" + sh, n, [&] { y = ops::narrow(a, 1, 1, C / 2); });
  if (selected("ew_bilinear2x" + sh)) report_stream("ew_bilinear2x" + sh, 5 * n, [&] { y = ops::upsample_bilinear2x(a); });
}

// the layout passes of the 3x3 convolutions (CPU device only): the zero-bordered copy of a
// stride-1 input (c32 at 256^2, batch 4), the phase split of a blurred stride-2 input (257^2),
// and the col2im of G's transposed convolution (32 channels, 128^2 -> 257^2, k3 stride 2)
void bench_layout() {
  auto& rt = Runtime::get();
  if (rt.flavor() != KernelFlavor::Cpu) return;
  const int planes = 4 * 32;
  auto input = [&](int H) { return Tensor::from_host(host_random(size_t(planes) * H * H, 8), {4, 32, H, H}); };
  BufferPtr out;
  if (selected("layout_bordered_c32_256")) {
    Tensor x = input(256);
    report_stream("layout_bordered_c32_256", 2.0 * x.numel() * sizeof(float),
                  [&] { out = detail::conv3x3_bordered_copy(planes, 256, 256, 1, 256, 256, x.mem()); });
  }
  if (selected("layout_phase_split_c32_257")) {
    Tensor x = input(257);
    report_stream("layout_phase_split_c32_257", 2.0 * x.numel() * sizeof(float),
                  [&] { out = detail::conv3x3_phase_split(planes, 257, 257, 0, 128, 128, x.mem()); });
  }
  if (selected("layout_col2im_s2_c32_257")) {
    const ConvDesc d = make_conv_desc(4, 32, 257, 257, 64, 3, 3, 2, 0);  // the forward whose adjoint this is
    const size_t ncol = size_t(4) * 32 * 9 * d.OH * d.OW;
    Tensor col = Tensor::from_host(host_random(ncol, 9), {1, 1, 1, int(ncol)});
    BufferPtr gx = rt.alloc(size_t(planes) * 257 * 257 * sizeof(float));
    report_stream("layout_col2im_s2_c32_257", double(ncol + size_t(planes) * 257 * 257) * sizeof(float),
                  [&] { detail::col2im(d, col.mem(), 0, 4, gx->mem()); });
  }
}

// ---------------------------------------------------------------- FMA peak
// The device's float FMA ceiling: 12 independent FMA chains of V-float vectors per work-item (no
// memory traffic; V = Runtime::simd, 16 or 8, so the chains fit the vector registers), one
// work-item per compute unit and 64 in all. Printed with ref=none: it is the roof every GEMM /
// convolution number here (ours and OpenBLAS's) sits under.
const char* kPeakSrc = R"CL(
#define VEC_(n) float##n
#define VEC(n) VEC_(n)
#define LOAD_(n) vload##n
#define LOAD(n) LOAD_(n)
#define STORE_(n) vstore##n
#define STORE(n) STORE_(n)
__kernel __attribute__((reqd_work_group_size(1, 1, 1)))
void fma_peak(__global float* x, int n) {
  VEC(V) b = LOAD(V)(0, x), c = b * 0.5f;
  VEC(V) a0 = b + 1, a1 = b + 2, a2 = b + 3, a3 = b + 4, a4 = b + 5, a5 = b + 6;
  VEC(V) a6 = b + 7, a7 = b + 8, a8 = b + 9, a9 = b + 10, a10 = b + 11, a11 = b + 12;
  for (int k = 0; k < n; ++k) {
    a0 = fma(b, c, a0); a1 = fma(b, c, a1); a2 = fma(b, c, a2); a3 = fma(b, c, a3);
    a4 = fma(b, c, a4); a5 = fma(b, c, a5); a6 = fma(b, c, a6); a7 = fma(b, c, a7);
    a8 = fma(b, c, a8); a9 = fma(b, c, a9); a10 = fma(b, c, a10); a11 = fma(b, c, a11);
  }
  STORE(V)(a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11, 1 + get_global_id(0), x);
}
)CL";

void bench_peak() {
  if (!selected("fma_peak")) return;
  auto& rt = Runtime::get();
  cl_int err = CL_SUCCESS;
  cl_program prog = clCreateProgramWithSource(rt.context(), 1, &kPeakSrc, nullptr, &err);
  cl_check(err, "clCreateProgramWithSource");
  cl_device_id dev = rt.device();
  const int V = rt.simd();
  const std::string opts = "-DV=" + std::to_string(V);
  cl_check(clBuildProgram(prog, 1, &dev, opts.c_str(), nullptr, nullptr), "clBuildProgram(fma_peak)");
  cl_kernel k = clCreateKernel(prog, "fma_peak", &err);
  cl_check(err, "clCreateKernel(fma_peak)");
  const size_t items = 64;
  const int n = g_quick ? 20000 : 100000;
  BufferPtr x = upload_random(16 * (items + 1), 1);
  cl_mem m = x->mem();
  cl_check(clSetKernelArg(k, 0, sizeof m, &m), "clSetKernelArg");
  cl_check(clSetKernelArg(k, 1, sizeof n, &n), "clSetKernelArg");
  double t = time_best(
      [&] {
        const size_t one = 1;
        cl_check(clEnqueueNDRangeKernel(rt.queue(), k, 1, nullptr, &items, &one, 0, nullptr, nullptr),
                 "clEnqueueNDRangeKernel(fma_peak)");
      },
      dev_sync);
  report("fma_peak", double(items) * n * 12 * V * 2 / t * 1e-9, 0);
  clReleaseKernel(k);
  clReleaseProgram(prog);
}

// ---------------------------------------------------------------- GEMM
void bench_gemm(const std::string& name, int M, int N, int K) {
  if (!selected(name)) return;
  GemmDesc d;
  d.M = M;
  d.N = N;
  d.K = K;
  d.lda = K;
  d.ldb = N;
  d.ldc = N;
  BufferPtr A = upload_random(size_t(M) * K, 1), B = upload_random(size_t(K) * N, 2),
            C = upload_random(size_t(M) * N, 3);
  const double flop = 2.0 * M * N * K;
  std::vector<Timed> fns{{[&] { gemm_cpu(d, A->mem(), B->mem(), C->mem()); }, dev_sync}};
#ifdef SEMM_HAVE_BLAS
  std::vector<float> a, b, c;
  if (!g_no_ref) {
    a = host_random(size_t(M) * K, 1), b = host_random(size_t(K) * N, 2), c.resize(size_t(M) * N);
    fns.push_back({[&] {
                     cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, M, N, K, 1.f, a.data(), K, b.data(), N,
                                 0.f, c.data(), N);
                   },
                   host_sync});
  }
#endif
  const std::vector<double> t = time_best(fns);
  const double ref = t.size() > 1 ? flop / t[1] * 1e-9 : 0;
  report(name, flop / t[0] * 1e-9, ref);
}

// ---------------------------------------------------------------- conv reference (host)
#ifdef SEMM_HAVE_BLAS
void parallel_for(int n, const std::function<void(int, int)>& f) {  // f(begin, end) on 2 threads
  int h = n / 2;
  std::thread th([&] { f(0, h); });
  f(h, n);
  th.join();
}
// cols[(c*9 + ky*3 + kx), y*OW + x] = x[c, st*y+ky-pad, st*x+kx-pad] (zero outside), 3x3 taps
void im2col3(const float* x, int C, int H, int W, int st, int pad, int OH, int OW, float* cols) {
  parallel_for(C, [&](int c0, int c1) {
    for (int c = c0; c < c1; ++c)
      for (int ky = 0; ky < 3; ++ky)
        for (int kx = 0; kx < 3; ++kx) {
          float* dst = cols + size_t(c * 9 + ky * 3 + kx) * OH * OW;
          for (int y = 0; y < OH; ++y) {
            int sy = st * y + ky - pad;
            float* row = dst + size_t(y) * OW;
            if (sy < 0 || sy >= H) {
              std::memset(row, 0, sizeof(float) * OW);
              continue;
            }
            const float* src = x + (size_t(c) * H + sy) * W;
            for (int xx = 0; xx < OW; ++xx) {
              int sx = st * xx + kx - pad;
              row[xx] = (sx >= 0 && sx < W) ? src[sx] : 0.f;
            }
          }
        }
  });
}
void col2im3(const float* cols, int C, int H, int W, int st, int pad, int OH, int OW, float* x) {
  parallel_for(C, [&](int c0, int c1) {
    for (int c = c0; c < c1; ++c) {
      float* xc = x + size_t(c) * H * W;
      std::memset(xc, 0, sizeof(float) * H * W);
      for (int ky = 0; ky < 3; ++ky)
        for (int kx = 0; kx < 3; ++kx) {
          const float* src = cols + size_t(c * 9 + ky * 3 + kx) * OH * OW;
          for (int y = 0; y < OH; ++y) {
            int sy = st * y + ky - pad;
            if (sy < 0 || sy >= H) continue;
            for (int xx = 0; xx < OW; ++xx) {
              int sx = st * xx + kx - pad;
              if (sx >= 0 && sx < W) xc[size_t(sy) * W + sx] += src[size_t(y) * OW + xx];
            }
          }
        }
    }
  });
}
#endif

enum class ConvPass { Fwd, BwdData, BwdWeight };

// stride 1: C -> C, pad 1 (the resolution-preserving layers); stride 2: C -> O on the blurred
// (H x W, odd) input, pad 0 (the downsampling layers of E and D).
void bench_conv(ConvPass pass, int Nb, int C, int H, int W, int st = 1, int O = 0) {
  if (O == 0) O = C;
  const int pad = st == 1 ? 1 : 0;
  ConvDesc d = make_conv_desc(Nb, C, H, W, O, 3, 3, st, pad);
  const char* pn = pass == ConvPass::Fwd ? "fwd" : pass == ConvPass::BwdData ? "bwd_data" : "bwd_weight";
  std::string name = std::string("conv3x3") + (st == 2 ? "s2_" : "_") + pn + "_c" + std::to_string(C) +
                     (O != C ? "o" + std::to_string(O) : "") + "_" + std::to_string(H) + "x" + std::to_string(W) +
                     (Nb > 1 ? "_b" + std::to_string(Nb) : "");
  if (!selected(name)) return;
  const size_t nx = size_t(Nb) * C * H * W, ny = size_t(Nb) * O * d.OH * d.OW, nw = size_t(O) * C * 9;
  BufferPtr x = upload_random(nx, 1), y = upload_random(ny, 2), w = upload_random(nw, 3);
  const double flop = 2.0 * Nb * O * d.OH * d.OW * C * 9;
  std::function<void()> fn;
  if (pass == ConvPass::Fwd) fn = [&] { conv2d_forward_raw(d, x->mem(), w->mem(), y->mem()); };
  if (pass == ConvPass::BwdData) fn = [&] { conv2d_backward_data_raw(d, y->mem(), w->mem(), x->mem()); };
  if (pass == ConvPass::BwdWeight) fn = [&] { conv2d_backward_weight_raw(d, x->mem(), y->mem(), w->mem()); };
  std::vector<Timed> fns{{fn, dev_sync}};
  // Where the default path is Winograd (host/conv_direct_cpu.cpp), the direct kernel too, as
  // <name>_direct (the switch is read when the launches are queued).
  const bool wino = detail::conv_winograd_applies(d, pass == ConvPass::Fwd ? 0 : pass == ConvPass::BwdData ? 1 : 2);
  if (wino)
    fns.push_back({[&] {
                     const int was = detail::set_conv_winograd(0);
                     fn();
                     detail::set_conv_winograd(was);
                   },
                   dev_sync});
#ifdef SEMM_HAVE_BLAS
  const int HW = H * W, P = d.OH * d.OW, K9 = C * 9;
  std::vector<float> hx, hy, hw, cols;
  if (!g_no_ref) {
    hx = host_random(nx, 1), hy = host_random(ny, 2), hw = host_random(nw, 3), cols.resize(size_t(K9) * P);
    std::function<void()> rf;
    if (pass == ConvPass::Fwd)
      rf = [&] {
        for (int n = 0; n < Nb; ++n) {
          im2col3(hx.data() + size_t(n) * C * HW, C, H, W, st, pad, d.OH, d.OW, cols.data());
          cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, O, P, K9, 1.f, hw.data(), K9, cols.data(), P, 0.f,
                      hy.data() + size_t(n) * O * P, P);
        }
      };
    if (pass == ConvPass::BwdData)
      rf = [&] {
        for (int n = 0; n < Nb; ++n) {
          cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, K9, P, O, 1.f, hw.data(), K9,
                      hy.data() + size_t(n) * O * P, P, 0.f, cols.data(), P);
          col2im3(cols.data(), C, H, W, st, pad, d.OH, d.OW, hx.data() + size_t(n) * C * HW);
        }
      };
    if (pass == ConvPass::BwdWeight)
      rf = [&] {
        for (int n = 0; n < Nb; ++n) {
          im2col3(hx.data() + size_t(n) * C * HW, C, H, W, st, pad, d.OH, d.OW, cols.data());
          cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, O, K9, P, 1.f, hy.data() + size_t(n) * O * P, P,
                      cols.data(), P, n == 0 ? 0.f : 1.f, hw.data(), K9);
        }
      };
    fns.push_back({rf, host_sync});
  }
#endif
  const size_t iref = wino ? 2 : 1;  // the reference's slot, if it ran
  const std::vector<double> t = time_best(fns);
  if (wino) report(name + "_direct", flop / t[1] * 1e-9, 0);
  const double ref = t.size() > iref ? flop / t[iref] * 1e-9 : 0;
  report(name, flop / t[0] * 1e-9, ref);
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0)
      g_quick = true;
    else if (std::strcmp(argv[i], "--no-ref") == 0)
      g_no_ref = true;
    else if (std::strncmp(argv[i], "--only=", 7) == 0)
      g_only = argv[i] + 7;
    else if (std::strncmp(argv[i], "--gemm=", 7) == 0 && std::sscanf(argv[i] + 7, "%d,%d,%d", &g_shape[0], &g_shape[1], &g_shape[2]) == 3)
      ;
    else {
      std::fprintf(stderr, "usage: %s [--quick] [--no-ref] [--only=<substring of case names>] [--gemm=M,N,K]\n",
                   argv[0]);
      return 2;
    }
  }
#ifdef SEMM_HAVE_BLAS
  // The reference is OpenBLAS with the kernel it picks for this CPU: these two variables are
  // read when the library loads, so drop them and start again.
  if (std::getenv("OPENBLAS_CORETYPE") || std::getenv("OPENBLAS_L2_SIZE")) {
    unsetenv("OPENBLAS_CORETYPE");
    unsetenv("OPENBLAS_L2_SIZE");
    std::fprintf(stderr, "bench_kernels: re-executing without OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE\n");
    execv("/proc/self/exe", argv);
    std::perror("execv(/proc/self/exe)");
    return 1;
  }
  const int ncores = int(std::max(1u, std::thread::hardware_concurrency()));
  openblas_set_num_threads(ncores);
  std::printf("reference: OpenBLAS core=%s threads=%d\n", openblas_get_corename(), openblas_get_num_threads());
#else
  std::printf("reference: none (built without BLAS)\n");
#endif
  auto& rt = Runtime::get();
  std::printf("device: %s (%s kernels)\n", describe(rt.info()).c_str(),
              rt.flavor() == KernelFlavor::Cpu ? "cpu-shaped" : "gpu-shaped");
  std::printf("%-36s %9s %9s %8s\n", "case (GFLOP/s)", "ours", "openblas", "ratio");

  if (g_shape[0] > 0) {  // one GEMM of the given shape only
    bench_gemm("gemm_m" + std::to_string(g_shape[0]) + "_n" + std::to_string(g_shape[1]) + "_k" +
                   std::to_string(g_shape[2]),
               g_shape[0], g_shape[1], g_shape[2]);
    return 0;
  }
  bench_peak();
  const int sq_all[] = {256, 512, 1024, 2048};
  for (int s : sq_all) {
    if (g_quick && s == 2048) continue;
    bench_gemm("gemm_" + std::to_string(s), s, s, s);
  }
  struct G {
    int M, N, K;
  };
  std::vector<G> conv_shapes = {{32, 65536, 288},   {64, 16384, 576},   {64, 65536, 576},  {128, 4096, 1152},
                                {128, 16384, 1152}, {128, 65536, 1152}, {256, 4096, 2304}, {256, 1024, 2304},
                                {512, 4096, 4608},  {512, 256, 4608},   {512, 64, 4608}};
  if (g_quick) conv_shapes = {{32, 65536, 288}, {128, 4096, 1152}, {512, 256, 4608}};
  for (auto& g : conv_shapes)
    bench_gemm("gemm_m" + std::to_string(g.M) + "_n" + std::to_string(g.N) + "_k" + std::to_string(g.K), g.M, g.N, g.K);

  struct L {
    int C, H;
  };
  std::vector<L> layers = {{32, 256}, {64, 128}, {128, 64}, {128, 32}, {256, 32}, {256, 16}, {512, 8}, {512, 4}};
  if (g_quick) layers = {{32, 256}, {128, 64}, {512, 8}};
  const int batches[] = {1, 4};
  for (ConvPass p : {ConvPass::Fwd, ConvPass::BwdData, ConvPass::BwdWeight})
    for (auto& l : layers)
      for (int nb : batches) {
        if (g_quick && nb == 4) continue;
        bench_conv(p, nb, l.C, l.H, l.H);
      }
  // blurs: G after each transposed conv (257 -> 256), D before each stride-2 conv (pad 2), the
  // skip blur with down 2 and its adjoint (up 2); 4 maps x channels
  bench_fir("fir_blur_g_c32_257", 4 * 32, 257, 1, 1, 1, 1);
  bench_fir("fir_blur_d_c32_256", 4 * 32, 256, 1, 1, 2, 2);
  bench_fir("fir_blur_d_c128_64", 4 * 128, 64, 1, 1, 2, 2);
  bench_fir("fir_blur_down2_c32_256", 4 * 32, 256, 1, 2, 1, 1);
  bench_fir("fir_blur_up2_c32_128", 4 * 32, 128, 2, 1, 2, 1);
  bench_fir("fir_blur_down2_c128_64", 4 * 128, 64, 1, 2, 1, 1);
  bench_fir("fir_blur_down2_c64_128", 4 * 64, 128, 1, 2, 1, 1);
  bench_fir("fir_blur_g_c256_65", 4 * 256, 65, 1, 1, 1, 1);
  bench_fir("fir_blur_g_c64_129", 4 * 64, 129, 1, 1, 1, 1);
  bench_fir("fir_blur_d_c64_128", 4 * 64, 128, 1, 1, 2, 2);
  bench_fir("fir_blur_d_c256_32", 4 * 256, 32, 1, 1, 2, 2);
  bench_fir("fir_blur_d_c512_8", 4 * 512, 8, 1, 1, 2, 2);
  bench_fir("fir_blur_up2_c128_64", 4 * 128, 64, 2, 1, 2, 1);
  bench_fir("fir_blur_up2_c256_32", 4 * 256, 32, 2, 1, 2, 1);
  bench_fir("fir_blur_up2_c512_8", 4 * 512, 8, 2, 1, 2, 1);
  bench_rng();
  bench_elementwise(32, 256);
  bench_elementwise(128, 64);
  bench_layout();
  // downsampling layers: blurred input (2*OH + 1)^2, C -> min(2C, 512), batch 4
  std::vector<L> down = {{32, 257}, {64, 129}, {128, 65}, {256, 33}, {512, 17}, {512, 9}};
  if (g_quick) down = {{32, 257}, {256, 33}};
  for (ConvPass p : {ConvPass::Fwd, ConvPass::BwdData, ConvPass::BwdWeight})
    for (auto& l : down) bench_conv(p, 4, l.C, l.H, l.H, 2, std::min(2 * l.C, 512));
  return 0;
}
