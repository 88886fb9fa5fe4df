// Correctness of the CPU-shaped 3x3 convolution kernels (cl/conv_direct_cpu.cl, the out-channel,
// weights-in-place, Winograd and stride-2 kernels), run on whatever OpenCL device the runtime
// picks (PoCL CPU in CI), against double-precision host references (tolerance:
// tests/kernel_check.h).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "host/conv_raw.h"
#include "host/gemm.h"
#include "host/ops.h"
#include "host/runtime.h"
#include "kernel_check.h"

using namespace semm;
using namespace semm::test;

// ------------------------------------------------------------------------------------------
// Direct 3x3 stride-1 pad-1 convolutions.
namespace {

struct ConvCase {
  int N, C, O, H, W;
  int pad = 1;  // 1: "same"; 0: "valid" (output (H-2) x (W-2))
  int stride = 1;
};

ConvDesc conv_desc(const ConvCase& c) { return make_conv_desc(c.N, c.C, c.H, c.W, c.O, 3, 3, c.stride, c.pad); }

// Compares got with ref (sum of |terms| in scale) for dot products of length K.
int compare(const std::vector<float>& got, const std::vector<double>& ref, const std::vector<double>& scale, long K,
            const char* what) {
  int bad = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    double err = std::fabs(double(got[i]) - ref[i]);
    if (!(err <= tol(K, scale[i]))) {
      if (bad < 3) std::printf("  %s mismatch at %zu: got %.9g want %.9g\n", what, i, got[i], ref[i]);
      ++bad;
    }
  }
  return bad;
}

enum class Pass { Fwd, BwdData, BwdWeight };

int run_conv_case(const ConvCase& c, Pass pass, std::mt19937& g) {
  const ConvDesc d = conv_desc(c);
  const int N = c.N, C = c.C, O = c.O, H = c.H, W = c.W, OH = d.OH, OW = d.OW, p = c.pad, st = c.stride;
  const size_t nx = size_t(N) * C * H * W, ny = size_t(N) * O * OH * OW, nw = size_t(O) * C * 9;
  std::vector<float> hx = randv(nx, g), hy = randv(ny, g), hw = randv(nw, g);
  auto X = [&](int n, int ch, int y, int x) -> double {
    return (y < 0 || y >= H || x < 0 || x >= W) ? 0.0 : hx[((size_t(n) * C + ch) * H + y) * W + x];
  };
  auto GY = [&](int n, int o, int y, int x) -> double {
    return (y < 0 || y >= OH || x < 0 || x >= OW) ? 0.0 : hy[((size_t(n) * O + o) * OH + y) * OW + x];
  };
  auto WT = [&](int o, int ch, int ky, int kx) -> double { return hw[((size_t(o) * C + ch) * 3 + ky) * 3 + kx]; };
  std::vector<double> ref, scale;
  std::vector<float> poison;
  long K = 0;
  bool handled = false;
  std::vector<float> got;
  if (pass == Pass::Fwd) {
    K = long(C) * 9;
    for (int n = 0; n < N; ++n)
      for (int o = 0; o < O; ++o)
        for (int y = 0; y < OH; ++y)
          for (int x = 0; x < OW; ++x) {
            double s = 0, a = 0;
            for (int ch = 0; ch < C; ++ch)
              for (int ky = 0; ky < 3; ++ky)
                for (int kx = 0; kx < 3; ++kx) {
                  double t = X(n, ch, st * y + ky - p, st * x + kx - p) * WT(o, ch, ky, kx);
                  s += t;
                  a += std::fabs(t);
                }
            ref.push_back(s);
            scale.push_back(a);
          }
    BufferPtr dx = upload(hx), dw = upload(hw), dy = upload(std::vector<float>(ny, NAN));
    handled = conv2d_forward_direct_cpu(d, dx->mem(), dw->mem(), dy->mem());
    got = download(dy, ny);
  } else if (pass == Pass::BwdData) {
    K = long(O) * 9;
    ref.assign(nx, 0.0);
    scale.assign(nx, 0.0);
    for (int n = 0; n < N; ++n)  // scatter every term of the forward into the input position it read
      for (int o = 0; o < O; ++o)
        for (int y = 0; y < OH; ++y)
          for (int x = 0; x < OW; ++x)
            for (int ch = 0; ch < C; ++ch)
              for (int ky = 0; ky < 3; ++ky)
                for (int kx = 0; kx < 3; ++kx) {
                  const int iy = st * y + ky - p, ix = st * x + kx - p;
                  if (iy < 0 || iy >= H || ix < 0 || ix >= W) continue;
                  const size_t i = ((size_t(n) * C + ch) * H + iy) * W + ix;
                  double t = GY(n, o, y, x) * WT(o, ch, ky, kx);
                  ref[i] += t;
                  scale[i] += std::fabs(t);
                }
    BufferPtr dgy = upload(hy), dw = upload(hw), dgx = upload(std::vector<float>(nx, NAN));
    handled = conv2d_backward_data_direct_cpu(d, dgy->mem(), dw->mem(), dgx->mem());
    if (!handled && st == 2) {  // declined by design (slower than GEMM + col2im): check that fallback
      conv2d_backward_data_raw(d, dgy->mem(), dw->mem(), dgx->mem());
      handled = true;
    }
    got = download(dgx, nx);
  } else {
    K = long(N) * OH * OW;
    for (int o = 0; o < O; ++o)
      for (int ch = 0; ch < C; ++ch)
        for (int ky = 0; ky < 3; ++ky)
          for (int kx = 0; kx < 3; ++kx) {
            double s = 0, a = 0;
            for (int n = 0; n < N; ++n)
              for (int y = 0; y < OH; ++y)
                for (int x = 0; x < OW; ++x) {
                  double t = GY(n, o, y, x) * X(n, ch, st * y + ky - p, st * x + kx - p);
                  s += t;
                  a += std::fabs(t);
                }
            ref.push_back(s);
            scale.push_back(a);
          }
    BufferPtr dx = upload(hx), dgy = upload(hy), dgw = upload(std::vector<float>(nw, NAN));
    handled = conv2d_backward_weight_direct_cpu(d, dx->mem(), dgy->mem(), dgw->mem());
    if (!handled && st == 2 && OH * OW <= 256) {  // declined by design: check the fallback it leaves to
      conv2d_backward_weight_raw(d, dx->mem(), dgy->mem(), dgw->mem());
      handled = true;
    }
    got = download(dgw, nw);
  }
  if (!handled) {
    std::printf("  direct kernel declined a 3x3 s%d p%d case\n", st, p);
    return 1;
  }
  return compare(got, ref, scale, K, pass == Pass::Fwd ? "fwd" : pass == Pass::BwdData ? "bwd_data" : "bwd_weight");
}

std::vector<ConvCase> conv_cases() {
  return {
      {1, 1, 1, 1, 1},       {2, 3, 5, 7, 9},     {3, 17, 3, 5, 33}, {2, 3, 17, 17, 40},
      {1, 9, 8, 1, 65},      {2, 20, 11, 4, 4},   {1, 31, 9, 3, 31}, {2, 4, 16, 32, 32},
      {1, 2, 3, 65, 3},      {2, 180, 180, 3, 3},  // weights over the L2 budget: segment-fastest order
      {1, 10, 10, 100, 300},                       // backward weight in several pixel chunks
      {4, 100, 100, 17, 17},                       // backward weight in several image groups
      {3, 20, 48, 12, 12},                         // small plane: backward weight as one GEMM over the batch
      {2, 3, 17, 40, 65},                          // forward with packed weights (few in channels, many pixels)
      // pad 0 ("valid", after an explicit reflection pad): output (H-2) x (W-2)
      {1, 1, 1, 3, 3, 0},    {2, 3, 5, 7, 9, 0},  {3, 17, 3, 19, 35, 0}, {2, 4, 16, 34, 34, 0},
      {1, 2, 3, 67, 5, 0},   {1, 10, 10, 102, 302, 0},  // backward weight in several pixel chunks
      {1, 5, 9, 66, 70, 0},                             // forward with packed weights
      // stride 2 (pad 0 after a blur, and pad 1), odd and even sizes
      {1, 1, 1, 3, 3, 0, 2},   {2, 3, 5, 7, 9, 0, 2},   {3, 17, 3, 19, 34, 0, 2}, {2, 4, 16, 65, 65, 0, 2},
      {1, 9, 8, 4, 66, 0, 2},  {2, 3, 5, 8, 9, 1, 2},   {1, 20, 11, 17, 31, 1, 2}, {2, 4, 16, 64, 64, 1, 2},
      {1, 10, 10, 257, 441, 0, 2},                        // backward weight in several pixel chunks; packed weights
      {2, 3, 13, 129, 65, 1, 2},                          // packed weights, pad 1
      {2, 180, 180, 9, 9, 0, 2},                          // weights over the L2 budget
      // Winograd F(2x2, 3x3) (cl/conv_wino_cpu.cl) by default: >= 64 in channels, W >= 32, even
      // sizes, >= 4096 output pixels, F(4x4) instead where sizes are multiples of 4 (mode 2 below
      // takes every even-sized case on F(2x2), mode 3 every multiple of 4 on F(4x4))
      {1, 64, 31, 2, 32},     // one tile row, out channels not a multiple of the block
      {2, 65, 17, 6, 34},     // tile vectors across tile rows (flattened)
      {2, 64, 17, 32, 64},    // vectors along tile rows (Winograd by default)
      {2, 64, 24, 4, 80},     // ... with a partial last vector per row
      {1, 64, 100, 2, 32},    // out-channel blocks split over work-items
      {1, 20, 64, 64, 64},    // backward data only (64 in channels there; Winograd by default)
      {1, 64, 64, 2, 2048},   // forward and backward data by Winograd by default
      {1, 64, 20, 6, 66, 0},  // pad 0 forward
      {1, 20, 64, 6, 66, 0},  // pad 0 backward data: gy bordered by 2 (phase_split with pad 2)
      {1, 70, 66, 3, 34, 0},  // odd output height: stays on the direct kernels
      // Winograd F(4x4, 3x3) (cl/conv_wino4_cpu.cl; sizes multiples of 4, mode 3 below takes every
      // such case): one tile row, out channels not a multiple of the block; flattened tile
      // vectors; rows with a partial last vector; out-channel blocks split over work-items
      {1, 64, 31, 4, 64},     {2, 65, 17, 8, 36},  {2, 64, 24, 8, 96},  {1, 64, 100, 4, 64},
      // ... read in place (pad 1, W a multiple of 64): vectors with neighbours on both sides; W = 32
      // (two tile rows per vector), an odd number of tile rows
      {2, 5, 7, 8, 128},      {1, 33, 17, 12, 192}, {2, 9, 5, 12, 32},
      // ... and the F(4x4) weight gradient (cl/conv_wino4_grad_cpu.cl; H a multiple of 4, W of 16,
      // by default from 32 channels): quarter vectors across images and a partial last vector,
      // out channels split in groups (few jobs) with a group not a multiple of the block, in
      // channels not a multiple of 16, several jobs per work-item, pad 0
      {3, 17, 33, 4, 16},     {2, 31, 9, 20, 48},  {1, 33, 70, 4, 32},  {2, 40, 36, 32, 32},
      {1, 3, 65, 10, 34, 0},
      // stride 1 on whole-vector rows (W a multiple of 32), read in place (conv3x3_rows): first and
      // last segment of a row, interior ones, one row, packed weights (few in channels, >= 4096
      // pixels), pad 0
      {1, 3, 17, 65, 64},  {2, 5, 9, 7, 96},   {1, 3, 5, 1, 32}, {3, 31, 17, 3, 128},
      {1, 4, 6, 5, 98, 0}, {2, 17, 3, 3, 34, 0},
      // small images vectorised along out channels (conv3x3_oc; every case in mode 2 below):
      // 16 x 16 transposes of the weights (in channels a multiple of 16) or one at a time,
      // a partial block of out channels, tiles of two rows (W = 4), pad 0; 8 x 8 planes
      // (conv3x3_oc_img at 8 floats: in-channel chunks of 8, a partial last one)
      {2, 16, 40, 8, 8},   {1, 33, 17, 16, 16}, {3, 5, 64, 4, 4}, {1, 48, 32, 2, 8}, {2, 7, 9, 10, 10, 0},
      {1, 64, 64, 8, 8},   {3, 17, 20, 8, 8},   {2, 20, 17, 4, 16},
      // ... 16-pixel planes as a GEMM on the weights in place (conv3x3_wa at 8 floats; in wa mode 2
      // below every plane of a multiple of 16 pixels, several pixel blocks per image): a partial
      // block of out channels, pad 0, rows of 8, and the existing 4 x 4 and 2 x 8 cases above
      {3, 5, 13, 4, 4},    {2, 17, 7, 6, 6, 0}, {1, 31, 65, 4, 4}, {2, 3, 9, 2, 8},
      // ... and the stride-2 forward to 4 x 4 (pad 0 and 1) and to 8 x 8 at batch 1
      {2, 9, 20, 9, 9, 0, 2}, {3, 5, 13, 8, 8, 1, 2}, {1, 6, 7, 17, 17, 0, 2},
      // ... and at stride 2 with pad 0, x read in place (and the input gradient, gy bordered; by
      // default up to 64 in channels)
      {2, 64, 40, 17, 17, 0, 2}, {1, 64, 32, 9, 9, 0, 2}, {1, 70, 33, 33, 65, 0, 2},
      // ... and the stride-2 input gradient with pixels in the lanes (cl/conv_s2t_cpu.cl; by
      // default up to 64 channels from 96 columns, every pad-0 case in the test below): even
      // sizes, channels not a multiple of the register block, several segments per row
      {2, 5, 7, 18, 130, 0, 2}, {1, 17, 3, 7, 97, 0, 2},
      // ... and the stride-2 forward onto rows of 128 (at 16 floats tiles of 4 pixels x 64 out channels);
      // an image in two chunks of rows of the out-channel weight gradient (cl/conv_s2w_cpu.cl)
      {1, 3, 17, 5, 257, 0, 2}, {1, 3, 5, 37, 129, 0, 2},
  };
}

}  // namespace

TEST_CASE("direct 3x3 convolutions match a double-precision reference") {
  std::mt19937 g(77);
  // The default choice of kernels; Winograd F(2x2) (stride 1, even sizes) and F(4x4) (sizes
  // multiples of 4) everywhere they apply; the
  // direct kernels only (oc mode 0), reading rows in place where they can or from the bordered
  // copy only (rows mode 0); the out-channel-vectorised kernel everywhere it applies (oc mode 2,
  // weights in place off); the weights-in-place kernel everywhere it applies (wa mode 2)
  struct Modes {
    int wino, rows, oc, wa;
  };
  for (int simd : {16, 8})
  for (Modes m : {Modes{1, 1, 1, 1}, Modes{2, 1, 1, 1}, Modes{3, 1, 1, 1}, Modes{0, 1, 0, 0}, Modes{0, 0, 0, 0},
                  Modes{0, 1, 2, 0}, Modes{0, 1, 1, 2}}) {
    if (simd == 8 && m.rows == 1 && m.wino == 0 && m.oc == 0) continue;  // (no rows in place at 8: same as {0, 0, 0})
    SimdScope scope(simd);
    const int was = detail::set_conv_winograd(m.wino), was_rows = detail::set_conv_rows(m.rows),
              was_oc = detail::set_conv_oc(m.oc), was_wa = detail::set_conv_wa(m.wa);
    for (const ConvCase& c : conv_cases())
      for (Pass p : {Pass::Fwd, Pass::BwdData, Pass::BwdWeight}) {
        // not affected: the weight gradient outside the default and Winograd modes; stride 2 in
        // Winograd mode; in wa mode 2 all but the forward (stride 1 or 2) and the stride-1 input
        // gradient onto planes of a multiple of 16 pixels, at most 4096
        if (m.wino == 0 && p == Pass::BwdWeight) continue;
        if (c.stride != 1 && m.wino >= 2) continue;
        const ConvDesc cd = conv_desc(c);
        const int wa_plane = p == Pass::Fwd ? cd.OH * cd.OW : c.H * c.W;
        if (m.wa == 2 && (p == Pass::BwdWeight || (c.stride != 1 && p != Pass::Fwd) || wa_plane > 4096 ||
                          wa_plane % 16 != 0))
          continue;
        INFO("N=" << c.N << " C=" << c.C << " O=" << c.O << " H=" << c.H << " W=" << c.W << " pad=" << c.pad
                   << " stride=" << c.stride << " pass=" << int(p) << " modes winograd " << m.wino << " rows "
                   << m.rows << " oc " << m.oc << " wa " << m.wa << " simd " << simd);
        CHECK(run_conv_case(c, p, g) == 0);
      }
    detail::set_conv_winograd(was);
    detail::set_conv_rows(was_rows);
    detail::set_conv_oc(was_oc);
    detail::set_conv_wa(was_wa);
  }
}

// A choice of kernel must not change a result (a reconstruction equals frame 0 of an
// interpolation bit for bit, whatever the batch size): the weights-in-place kernel against the
// out-channel and the direct kernels on small planes, forward (stride 1 and 2) and input gradient.
TEST_CASE("small planes give the same bits on every 3x3 kernel") {
  std::mt19937 g(91);
  const int was_w = detail::set_conv_winograd(0), was_oc = detail::set_conv_oc(1), was_wa = detail::set_conv_wa(1);
  for (int simd : {8, 16})  // (at 16 floats 8 x 8 planes take whole-plane work-items)
  for (const ConvCase& c : std::vector<ConvCase>{{3, 17, 13, 4, 4}, {2, 9, 20, 6, 6, 0}, {1, 24, 7, 8, 8},
                                                 {2, 9, 20, 9, 9, 0, 2}, {1, 6, 7, 17, 17, 0, 2}})
    for (Pass p : {Pass::Fwd, Pass::BwdData}) {
      SimdScope scope(simd);
      if (c.stride == 2 && p == Pass::BwdData) continue;  // (the forward only)
      const ConvDesc d = conv_desc(c);
      const size_t nx = size_t(c.N) * c.C * c.H * c.W, ny = size_t(c.N) * c.O * d.OH * d.OW;
      const size_t nin = p == Pass::Fwd ? nx : ny, nout = p == Pass::Fwd ? ny : nx;
      BufferPtr in = upload(randv(nin, g)), w = upload(randv(size_t(c.O) * c.C * 9, g));
      std::vector<std::vector<float>> outs;
      for (int k = 0; k < 3; ++k) {  // weights in place; out channels in the lanes; direct
        detail::set_conv_wa(k == 0 ? 2 : 0);
        detail::set_conv_oc(k == 1 ? 2 : 0);
        BufferPtr out = upload(std::vector<float>(nout, NAN));
        if (p == Pass::Fwd)
          REQUIRE(conv2d_forward_direct_cpu(d, in->mem(), w->mem(), out->mem()));
        else
          REQUIRE(conv2d_backward_data_direct_cpu(d, in->mem(), w->mem(), out->mem()));
        outs.push_back(download(out, nout));
      }
      INFO("N=" << c.N << " C=" << c.C << " O=" << c.O << " H=" << c.H << " W=" << c.W << " pass=" << int(p)
                << " simd " << simd);
      CHECK(std::memcmp(outs[0].data(), outs[1].data(), nout * sizeof(float)) == 0);
      CHECK(std::memcmp(outs[0].data(), outs[2].data(), nout * sizeof(float)) == 0);
    }
  detail::set_conv_winograd(was_w);
  detail::set_conv_oc(was_oc);
  detail::set_conv_wa(was_wa);
}

TEST_CASE("the F(4x4) weight gradient is the same bit for bit whatever the number of work-items") {
  // (test_mpi compares runs on 1 and 2 compute units; the partial sums follow the sizes only)
  std::mt19937 g(91);
  const int N = 3, C = 33, O = 40, H = 16, W = 32;
  const size_t nx = size_t(N) * C * H * W, ny = size_t(N) * O * H * W, nw = size_t(O) * C * 9;
  BufferPtr x = upload(randv(nx, g)), gy = upload(randv(ny, g));
  for (int simd : {16, 8}) {
    SimdScope scope(simd);
    std::vector<float> first;
    for (size_t items : {1, 2, 3, 5, 16}) {
      BufferPtr gw = upload(std::vector<float>(nw, NAN));
      // 16-tile jobs: 6 of them, so 6 ranges over 1 .. 5 items and out-channel groups at 16
      detail::conv3x3_winograd4_weight_grad({N, C, O, H, W, x->mem(), H, W, 1, gy->mem(), gw->mem(), 6, 16, items, {}});
      const std::vector<float> got = download(gw, nw);
      if (first.empty()) first = got;
      INFO("simd " << simd << " items " << items);
      CHECK(std::memcmp(got.data(), first.data(), nw * sizeof(float)) == 0);
    }
  }
}

TEST_CASE("the stride-2 input gradient with pixels in the lanes takes every pad-0 case") {
  std::mt19937 g(83);
  for (int simd : {16, 8}) {
    SimdScope scope(simd);
    const int was = detail::set_conv_s2t(2);
    for (const ConvCase& c : conv_cases()) {
      if (c.stride != 2 || c.pad != 0) continue;
      INFO("N=" << c.N << " C=" << c.C << " O=" << c.O << " H=" << c.H << " W=" << c.W << " simd " << simd);
      CHECK(run_conv_case(c, Pass::BwdData, g) == 0);
    }
    detail::set_conv_s2t(was);
  }
}

// The small-plane path (gy gathered channel-major, one GEMM per group of images, col2im from the
// (9C, images, pixels) columns) against the reference on every stride-2 case, and bit for bit
// against each image run alone (its GEMM takes all images' columns at once, so its sums must not
// depend on how many there are: a reconstruction equals frame 0 of an interpolation).
TEST_CASE("the stride-2 input gradient as one GEMM over the images takes every stride-2 case") {
  std::mt19937 g(97);
  const int was = detail::set_conv_s2t_small(2);
  std::vector<ConvCase> cases = conv_cases();
  cases.push_back({5, 130, 300, 9, 9, 0, 2});  // 4 x 4 gy from 128 channels (the default), 80 columns
  // ... 9C >= 8192 rows (solved as C^T: 8192 columns there): one image (16 columns) would take
  // K chunks of 288 (the GEMM's few-rows rule), nine (144) one chunk; whole_k keeps them alike
  cases.push_back({9, 912, 300, 9, 9, 0, 2});
  for (const ConvCase& c : cases) {
    if (c.stride != 2) continue;
    const ConvDesc d = conv_desc(c);
    INFO("N=" << c.N << " C=" << c.C << " O=" << c.O << " H=" << c.H << " W=" << c.W << " pad " << c.pad);
    CHECK(run_conv_case(c, Pass::BwdData, g) == 0);
    const size_t nx1 = size_t(c.C) * c.H * c.W, ny1 = size_t(c.O) * d.OH * d.OW;
    BufferPtr gy = upload(randv(c.N * ny1, g)), w = upload(randv(size_t(c.O) * c.C * 9, g));
    BufferPtr all = upload(std::vector<float>(c.N * nx1, NAN));
    REQUIRE(detail::conv3x3t_s2_small(d, gy->mem(), w->mem(), all->mem()));
    const std::vector<float> hall = download(all, c.N * nx1), hgy = download(gy, c.N * ny1);
    ConvDesc d1 = d;
    d1.N = 1;
    int differ = 0;
    for (int n = 0; n < c.N; ++n) {
      BufferPtr gy1 = upload(std::vector<float>(hgy.begin() + n * ny1, hgy.begin() + (n + 1) * ny1));
      BufferPtr one = upload(std::vector<float>(nx1, NAN));
      REQUIRE(detail::conv3x3t_s2_small(d1, gy1->mem(), w->mem(), one->mem()));
      differ += std::memcmp(download(one, nx1).data(), hall.data() + n * nx1, nx1 * sizeof(float)) != 0;
    }
    CHECK(differ == 0);
  }
  detail::set_conv_s2t_small(was);
}

TEST_CASE("the stride-2 weight gradient with out channels in the lanes takes every pad-0 case") {
  std::mt19937 g(89);
  SimdScope scope(16);  // (16-float devices only)
  const int was = detail::set_conv_s2w(2);
  std::vector<ConvCase> cases = conv_cases();
  cases.push_back({3, 1, 3, 513, 513, 0, 2});  // gy channels-last in two groups of images (8 MiB each)
  cases.push_back({2, 3, 5, 7, 11, 0, 2});     // odd rows: pixel pairs and a last single pixel
  for (const ConvCase& c : cases) {
    if (c.stride != 2 || c.pad != 0) continue;
    INFO("N=" << c.N << " C=" << c.C << " O=" << c.O << " H=" << c.H << " W=" << c.W);
    CHECK(run_conv_case(c, Pass::BwdWeight, g) == 0);
  }
  detail::set_conv_s2w(was);
}

TEST_CASE("direct convolutions decline what they do not handle") {
  ConvDesc d = conv_desc({1, 3, 4, 8, 8});
  d.stride = 3;
  d.OH = d.OW = 3;
  CHECK_FALSE(conv2d_forward_direct_cpu(d, nullptr, nullptr, nullptr));
  d = conv_desc({1, 3, 4, 8, 8});
  d.pad = 2;
  d.OH = d.OW = 10;
  CHECK_FALSE(conv2d_backward_data_direct_cpu(d, nullptr, nullptr, nullptr));
  d = conv_desc({1, 3, 4, 8, 8});
  d.kh = d.kw = 1;
  d.pad = 0;
  CHECK_FALSE(conv2d_backward_weight_direct_cpu(d, nullptr, nullptr, nullptr));
}
