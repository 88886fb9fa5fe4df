// CPU-shaped direct 3x3 convolutions, stride 1 (zero pad 1 or 0) and stride 2 for the forward and
// weight gradient (cl/conv_direct_cpu.cl; -DRO -DVN and -DS2, work-group size 1), Winograd for the
// larger stride-1 layers, out channels in the lanes for small images and stride 2 (cl/conv_ocvec_cpu.cl).
// Every other case returns false and the caller falls back to im2col + GEMM. Nothing here waits:
// scratch buffers stay referenced until their kernels are enqueued (the queue is in order).
#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <numeric>
#include <string>
#include <vector>

#include "host/conv_raw.h"
#include "host/gemm.h"

namespace semm {

namespace {
// Register blocks of the CPU kernels, per vector width (Runtime::simd). At 16 floats (32 zmm
// registers): the direct kernel takes 8 out channels x 2 float16 vectors of positions; stride 2
// takes 6 (the -DS2 loop spilled accumulators to the stack at 8; c32 -> 64 at 257^2: 128 vs 97
// GFLOP/s, c128 -> 256 at 65^2: 212 vs 172; 4, 5 and 7 were slower than 6, and so was 8 with
// packed weights). At 8 floats a float16 takes two of the 16 ymm registers, so the blocks shrink
// to at most 12 registers of accumulators: direct 6 x 1 (4 slower), stride 2 4 x 1, out-channel 4
// pixels x 16, Winograd 6 x 1; the weight gradient runs conv3x3_bwd_w8 (float8, one kernel row at
// a time), and rows are not read in place (conv3x3_rows at VN 1 ran at half the bordered copy's
// speed, c128 32^2 82 vs 179 GFLOP/s). Against the 16-float blocks on a 2-core Zen 3 (AVX2),
// GFLOP/s: fwd c32 256^2 43 -> 108-121, c128 64^2 b4 (Winograd) 111 -> 281, c512 8^2 31 -> 100-114;
// bwd data c256 16^2 b4 26 -> 150; weight gradient c32 256^2 54 -> 92-123 (im2col + GEMM: 47).
struct Shape {
  int ro, ro_s2, vn;   // direct kernel: out channels (stride 1, stride 2) x vn float16 vectors
  int oc_rp, oc_vn;    // out-channel kernel: pixels x oc_vn float16 vectors of out channels
  int oc_fwd_min_n;    // ... in the stride-1 forward from this many images
  int wino_ro, wino_vt;  // Winograd GEMM block: out channels x vectors of 16 tiles
  int wino4_ro, wino4_vt;  // ... F(4x4) (its transformed input is 36 x C x 16 vt floats)
  int wino4g_ro;         // F(4x4) weight gradient: out channels per block (x 16 in channels)
  int wino_min_c;      // Winograd F(2x2) from this many in channels ...
  int wino4_min_c;     // ... F(4x4) from this many ...
  long wino_min_pixels;  // ... and output pixels (N x H x W; see kWinoMinTW)
  bool rows;           // conv3x3_rows (rows read in place) where rows_in_place allows
  int bw_rw;           // backward weight: out channels per work-item (cl/conv_direct_cpu.cl, RW)
  int seg() const { return 16 * vn; }  // output positions per direct work-item
};
// At 8 floats Winograd also takes 32 channels and batch-1 32^2 layers (best of 8, GFLOP/s against
// the default of 16 floats' thresholds: fwd c32 256^2 116-153 vs 98-126, c128 32^2 149-150 vs
// 81-131, c256 32^2 126-132 vs 81-134); 6 x 1 blocks beat 3 x 2 (c128 64^2 b4 212-215 vs 152).
// At 8 floats a single image's stride-1 forward stays direct (3 in-run alternations, direct / out-
// channel speed: c512 8^2 1.09-1.38, c256 16^2 1.16-1.18; 4 images: 0.90-0.92, 0.94-1.09).
// F(4x4) weight gradient: 6 x 16 at 8 floats (12 ymm accumulators; 0.93-1.56x, typically 1.1x, as
// fast as 4 x 16 in 3 alternations; 2 and 8 slower than 4). At 16 floats (2-core AVX-512 Xeon,
// speed ratios; README, "16-float devices"): F(4x4) from 32 channels (c32 256^2 1.29-1.88 against
// the out-channel kernel), F(2x2) from 64; F(4x4) blocks of 8 out channels x 2 tile vectors (against
// 6 x 2 0.93-1.08, mostly 1.04-1.07; 12 x 2 0.94-1.12; 3 or 4 vectors 0.60-1.08); its weight
// gradient 12 x 16 (6, 16, 24: 0.81-1.17); batch-1 32^2 layers direct (F(4x4) there 0.62-1.13).
constexpr Shape kShape16{8, 6, 2, 8, 2, 1, 6, 4, 8, 2, 12, 64, 32, 4096, true, 3};
constexpr Shape kShape8{6, 4, 1, 4, 1, 2, 6, 1, 6, 1, 6, 32, 32, 1024, false, 4};
const Shape& shape() { return Runtime::get().simd() == 8 ? kShape8 : kShape16; }
constexpr size_t kL2Budget = size_t(1) << 20;  // bytes a core keeps hot across work-items
// Backward weight: pixel chunks whose gy and x rows (all channels) take this many bytes, and at
// least this many 16-pixel steps per work-item. 2 MiB / 1600 against 1 MiB / 400 (bench_kernels,
// 2 alternations, GFLOP/s): c128 32^2 b4 189-195 -> 215-219, c128 64^2 208-212 -> 220-224, c32
// 256^2 even (156-183 both); bench_train's conv3x3_bwd_w total 1644 / 1571 -> 1608 / 1537 ms.
constexpr size_t kBwdWChunkBytes = size_t(2) << 20;
constexpr long kMinStepsPerItem = 1600;
constexpr int kSmallPlane = 256;               // backward weight on planes up to this many pixels: GEMM
constexpr int kPackMaxInC = 32;                // stride-1 forward: packed weights up to this many in channels
constexpr long kPackMinPixels = 4096;          // ... and from this many output pixels (N x H x W)
constexpr size_t kMinCiPerItem = 128;          // forward / backward data: in channels x segments per work-item
// Winograd F(2x2, 3x3) (cl/conv_wino_cpu.cl), stride-1 forward / backward data from Shape::wino_min_c
// in channels and kWinoMinTW tile columns (W >= 32). 16 floats, batch 4, against direct (GFLOP/s):
// c128 64^2 311-359 vs 185-273, c128 32^2 334-383 vs 162-185, c64 128^2 234 vs 218, c32 256^2 157-191
// vs 222, 4x4 images 29 vs 92. 6 x 4 blocks beat 12 x 2 (c128 64^2 b18 436-522 vs 313-390).
constexpr int kWinoMinTW = 16;
// F(4x4, 3x3) (cl/conv_wino4_cpu.cl) where the sizes are multiples of 4 and W >= 32; F(2x2) or
// the direct kernels otherwise. In-run alternation at 8 floats (best of 9, one run), F(4x4) speed
// / the previous choice's (F(2x2); direct at 16^2), batch 1 / batch 4: fwd c32 256^2 1.09 / 1.02,
// c64 128^2 1.21 / 1.12, c128 64^2 0.99 / 1.24, c128 32^2 1.18 / 1.00, c256 32^2 0.98 / 1.21,
// c256 16^2 0.84 / 1.10; bwd data c32 256^2 1.17 / 1.07, c64 128^2 1.10 / 1.27, c128 64^2 1.04 /
// 1.44, c128 32^2 1.01 / 1.07, c256 32^2 0.96 / 1.18, c256 16^2 0.95 / 1.35. The choice does not
// depend on the batch size (16^2 batches gained, single 16^2 images lost): one that did broke
// test_editing_commands' bit-for-bit check that a reconstruction is frame 0 of an interpolation.
constexpr int kWino4MinW = 32;
// ... and over Shape::wino_min_pixels output pixels (N x H x W): below it (16 floats) the weight
// transform and the few jobs cost more than they save (batch 1: c128 32^2 186 vs 254, c256 32^2 187 vs 268)
// Weight gradient by Winograd: transformed input and output gradient of this many bytes per
// chunk of images (the 16 GEMMs accumulate over chunks).
constexpr size_t kWinoGradChunkBytes = size_t(64) << 20;
// ... F(2x2) from this many in and out channels and output pixels (16 GEMMs with both operands
// transposed when packed, 4x larger operands). GFLOP/s against direct (3 alternations): c64 128^2 b4
// 133-178 vs 179-207; c256 32^2 b1 282-296 vs 153-173; c128 faster in the benchmark, not in training
// (8.19 vs 8.13 s per iteration), with the pool's peak 3.61 -> 4.13 GiB.
constexpr int kWinoGradMinC = 256;
// F(4x4) weight gradient (cl/conv_wino4_grad_cpu.cl, jobs in host/conv_wino4_cpu.cpp) from this many
// in and out channels. Speed ratios against direct (F(2x2) at c256 32^2), batch 1 and 4, 2 runs: c32
// 256^2 1.45-1.71, c64 128^2 1.66-2.33, c128 64^2 1.62-2.17, c128 32^2 1.38-2.99, c256 32^2 1.04-1.40,
// c256 16^2 0.99-1.28 (batch 1) and 1.55-2.05 (batch 4).
constexpr int kWino4GradMinC = 32;
constexpr long kWinoGradMinPixels = 1024;
constexpr size_t kWinoItems = 32;  // persistent work-items, each with its own scratch

// Build options, made once per shape (every launch looks its kernels up by them): the direct
// kernel at stride 1 and (its own out-channel block) stride 2, and Winograd.
const std::string& by_shape(const std::string& o16, const std::string& o8) { return &shape() == &kShape8 ? o8 : o16; }
std::string direct_opts(const Shape& s, bool s2) {
  return "-DRO=" + std::to_string(s2 ? s.ro_s2 : s.ro) + " -DVN=" + std::to_string(s.vn) + " -DRW=" +
         std::to_string(s.bw_rw) + (s2 ? " -DS2" : "");
}
std::string wino_opts(const Shape& s) {
  return "-DRO=" + std::to_string(s.wino_ro) + " -DVT=" + std::to_string(s.wino_vt);
}
const std::string& options() {
  static const std::string o16 = direct_opts(kShape16, false), o8 = direct_opts(kShape8, false);
  return by_shape(o16, o8);
}
const std::string& options_s2() {
  static const std::string o16 = direct_opts(kShape16, true), o8 = direct_opts(kShape8, true);
  return by_shape(o16, o8);
}
const std::string& options_wino() {
  static const std::string o16 = wino_opts(kShape16), o8 = wino_opts(kShape8);
  return by_shape(o16, o8);
}
// 0: direct kernel only (SEMM_WINOGRAD=0), 1: Winograd where it is faster (default), 2: F(2x2)
// wherever it applies (even output sizes; SEMM_WINOGRAD=all, for tests), 3: F(4x4) wherever it
// applies (output sizes multiples of 4; SEMM_WINOGRAD=all4), 4: as 1 with F(2x2) only (=f2).
std::atomic<int>& winograd_mode() {
  static std::atomic<int> mode{[] {
    const std::string e = std::getenv("SEMM_WINOGRAD") ? std::getenv("SEMM_WINOGRAD") : "";
    return e == "0" ? 0 : e == "all" ? 2 : e == "all4" ? 3 : e == "f2" ? 4 : 1;
  }()};
  return mode;
}

// SEMM_CONV_ROWS=0: always the bordered copy (A/B runs, tests); default: rows read in place.
std::atomic<int>& rows_mode() {
  static std::atomic<int> mode{detail::env_switch("SEMM_CONV_ROWS")};
  return mode;
}

// Whether Winograd takes an N x INC -> H x W stride-1 forward / backward data (input bordered by
// spad), or the weight gradient of an N x C -> O, H x W layer (whole 16-tile vectors along rows).
// The tile size it takes (2 or 4; 0: not Winograd).
int wino_conv_kind(int N, int INC, int H, int W, int spad) {
  const int mode = winograd_mode().load();
  if (mode == 0 || H % 2 || W % 2 || spad > 2) return 0;
  const bool four = H % 4 == 0 && W % 4 == 0;
  if (mode == 2) return 2;
  if (mode == 3) return four ? 4 : 0;
  const Shape& sh = shape();
  if (long(N) * H * W < sh.wino_min_pixels) return 0;
  if (four && mode == 1 && W >= kWino4MinW && INC >= sh.wino4_min_c) return 4;
  return INC >= sh.wino_min_c && W / 2 >= kWinoMinTW ? 2 : 0;
}
bool wino_grad_applies(int N, int C, int O, int H, int W) {
  const int mode = winograd_mode().load();
  if (mode == 0 || H % 2 || W % 32) return false;
  return mode == 2 || (std::min(C, O) >= kWinoGradMinC && long(N) * H * W >= kWinoGradMinPixels);
}

// The F(4x4) weight gradient of an N x C -> O, H x W layer: H a multiple of 4, W of 16 (whole
// quarter vectors of 4 tiles per tile row); by default from kWino4GradMinC channels.
bool wino4_grad_applies(int N, int C, int O, int H, int W) {
  const int mode = winograd_mode().load();
  if (mode == 0 || mode == 2 || mode == 4 || H % 4 || W % 16) return false;
  return mode == 3 || std::min(C, O) >= kWino4GradMinC;
}

// SEMM_PROFILE=2 tag of a 3x3 launch: shape, pass and the direct convolution's GFLOP.
void tag_conv(int N, int INC, int OUTC, int H, int W, const char* what) {
  Runtime::get().set_profile_tag([&] {
    return "N" + std::to_string(N) + " " + std::to_string(INC) + "->" + std::to_string(OUTC) + " " + std::to_string(H) +
           "x" + std::to_string(W) + what + " gflop=" + std::to_string(2e-9 * 9 * N * INC * OUTC * H * W);
  });
}
// 3x3 with the given stride and zero padding 1 or 0 (e.g. after an explicit reflection pad or blur).
bool is_direct_3x3(const ConvDesc& d, int stride = 1) {
  return d.kh == 3 && d.kw == 3 && d.stride == stride && (d.pad == 0 || d.pad == 1) && d.N > 0 && d.C > 0 && d.O > 0 &&
         d.OH > 0 && d.OW > 0;
}
// Stride 2: phase stride of the phase-split copy for an OH x OW output ((OH+1) x (OW+1) per
// phase plus slack for the over-reads), and the copy itself (4 phases per plane).
int phase_plane(int OH, int OW) { return int(round_up(size_t(OH + 1) * (OW + 1) + shape().seg() + 16, 16)); }
BufferPtr phase_split(int planes, int H, int W, int pad, int OH, int OW, cl_mem src) {
  auto& rt = Runtime::get();
  const int PQ = phase_plane(OH, OW);
  BufferPtr xp = rt.alloc(size_t(planes) * 4 * PQ * sizeof(float));
  launch(rt.kernel("conv_direct_cpu", "phase_split", options()), {size_t(planes), 2}, {1, 1}, H, W, pad, OH + 1, OW + 1,
         PQ, src, xp->mem());
  return xp;
}

// Plane stride of the bordered copy for an H x W output: (H+2) x (W+2) plus over-read slack.
int padded_plane(int H, int W) { return int(round_up(size_t(H + 2) * (W + 2) + shape().seg() + 16, 16)); }

// Zero-bordered copy for an OH x OW output: planes of src (SH x SW) placed at row / column
// `off` of (OH+2) x (OW+2) planes (stride padded_plane). off = 1: a "same" input; off = 0: an
// input that already has its border; off = 2: the output gradient of a "valid" convolution.
BufferPtr bordered(int planes, int SH, int SW, int off, int OH, int OW, cl_mem src) {
  auto& rt = Runtime::get();
  const int XS = padded_plane(OH, OW);
  BufferPtr xp = rt.alloc(size_t(planes) * XS * sizeof(float));
  launch(rt.kernel("conv_direct_cpu", "repitch", options()), {size_t(planes)}, {1}, SH, SW, off, off, OW + 2, XS, src,
         long(0), xp->mem());
  return xp;
}

// Whether conv3x3_bordered reads a stride-1 input (C planes of SH x SW) in place (rows_pad):
// whole row segments (W a multiple of Shape::seg()), so every read stays inside its row (kernel
// conv3x3_rows), and planes whose stride spreads them over the L2 sets. A work-item reads the
// same rows of all C planes; at a stride of 128 KiB (2 MiB L2 / 16 ways) or a multiple they all
// fall in one set and miss: c32 256^2 batch 4 in place 215 vs 232 GFLOP/s from the copy, c128
// 32^2 (4 KiB planes) 262 -> 307 (fwd), 254 -> 292 (bwd data). At most 8 planes per set position.
constexpr size_t kL2SetPeriod = size_t(128) << 10;
bool rows_in_place(int C, int SH, int SW, int W) {
  const Shape& sh = shape();
  if (!sh.rows || W < sh.seg() || W % sh.seg() || !rows_mode().load()) return false;
  const size_t positions = kL2SetPeriod / std::gcd(size_t(SH) * SW * sizeof(float), kL2SetPeriod);
  return size_t(C) <= 8 * positions;
}

// Out channels in the lanes (cl/conv_ocvec_cpu.cl), tiles of Shape::oc_rp pixels x 16*oc_vn out
// channels: stride-1 forward / backward data on images at most kOcMaxW wide (the direct kernel's
// idles a third of its lanes at 8 x 8) or with at most kOcMaxInC in channels, from kOcMinPixels
// output pixels (N H W; below, the weight packing costs more than it saves; small planes go to
// conv3x3_wa first); every stride-2 forward with pad 0 (x in place, not its phase split). GFLOP/s
// against the direct kernel (2 alternations, stride 1 with Winograd off), batch 4 unless noted:
//   fwd       c512 8^2 192-196 -> 256-264, c256 16^2 245-252 -> 276-285 (batch 1 even), c32 256^2 196-208
//             -> 236-238 (batch 1 207-232 -> 238-248); c128 64^2 and 32^2 slower (270-306 -> 201-282);
//   bwd data  c512 8^2 148-155 -> 239-242 (batch 1 123-132 -> 142-160), c256 16^2 228 -> 267-273,
//             c32 256^2 200-213 -> 223-234 (4^2: conv3x3_wa);
//   stride 2  c32 -> 64 257^2 140 -> 234-242, c64 -> 128 129^2 186-200 -> 277-300, c128 -> 256
//             65^2 213-223 -> 278-281, c512 17^2 156 -> 239-253, c256 -> 512 33^2 210 -> 260-276.
// 8 x 48 tiles slower (c512 8^2: 57 vs 43 ms); training 7.29-7.46 vs 7.67-7.92 s (SEMM_CONV_OC=0). Planes of
// kOcImgMinPixels to kOcImgMaxPixels at 8 floats: conv3x3_oc_img (in-channel chunks over all tiles, the same sums;
// speed ratios: c512 8^2 fwd batch 2 / 4 / 18 1.07 / 1.14-1.17 / 1.18, bwd data batch 1 / 4 1.11 / 1.14, c128
// 8^2 1.07; 4^2 0.98-1.09, 16^2 0.94-1.01, stride 2 to 8^2 0.89-0.94: not taken).
constexpr int kOcMaxW = 16, kOcMaxInC = 64, kOcImgMinPixels = 17, kOcImgMaxPixels = 64;
// Stride-2 input prefetch 16 columns ahead, against none (8-float tiles, Zen 3, 5 runs, batch 4):
// c32 257^2 1.17-1.37, c64 129^2 1.09-1.16, c128 65^2 1.03-1.09, 33^2 1.00-1.02; 8 / 64 columns
// 0.81-0.96 of 16; in conv3x3t_s2_oc 0.88-0.98.
constexpr int kOcPrefetchMinSW = 64, kOcPrefetchCols = 16;
constexpr long kOcMinPixels = 64;
// Stride 2 at 16 floats onto rows of >= kOcWideOW16 pixels: 4 pixels x 4 vectors (each line of the
// 3 x INC input row streams feeds 64 out channels) for 8 x 2. Speed ratios (AVX-512 Xeon): 257^2 c32
// batch 4 / 18 1.24 / 1.28, c64 1.28; 129^2 0.89-0.92, 65^2 c64 0.93 / c128 1.06-1.17, 17^2 0.88.
constexpr int kOcWideOW16 = 128, kOcWideTile16 = 4;
// SEMM_CONV_OC=0: never (A/B runs); =all: wherever the shape allows (tests).
std::atomic<int>& oc_mode() {
  static std::atomic<int> mode{[] {
    const std::string e = std::getenv("SEMM_CONV_OC") ? std::getenv("SEMM_CONV_OC") : "";
    return e == "0" ? 0 : e == "all" ? 2 : 1;
  }()};
  return mode;
}
// Tiles of Shape::oc_rp output pixels fit an OH x OW output (within a row, or whole rows).
bool oc_tiles_fit(int OH, int OW) {
  const int rp = shape().oc_rp;
  return (OW % rp == 0 || rp % OW == 0) && (OH * OW) % rp == 0;
}
bool oc_applies(int N, int INC, int H, int W, int min_n = 1) {
  const int mode = oc_mode().load();
  if (mode == 0 || !oc_tiles_fit(H, W)) return false;
  return mode == 2 || ((W <= kOcMaxW || INC <= kOcMaxInC) && long(N) * H * W >= kOcMinPixels && N >= min_n);
}
bool oc_s2_applies(const ConvDesc& d) { return oc_mode().load() != 0 && d.pad == 0 && oc_tiles_fit(d.OH, d.OW); }
// out (N, OUTC, OH, OW) from xp and w (flip as in conv3x3_bordered): stride 1, xp from bordered()
// for an OH x OW output; stride 2, xp the input of a pad-0 convolution (planes IH x IW).
void conv3x3_oc(int N, int INC, int OUTC, int OH, int OW, cl_mem xp, cl_mem w, int flip, cl_mem out, int stride = 1,
                int IH = 0, int IW = 0) {
  auto& rt = Runtime::get();
  const Shape& sh = shape();
  const bool wide = stride == 2 && rt.simd() == 16 && OW >= kOcWideOW16;
  const int rp = wide ? kOcWideTile16 : sh.oc_rp, vn = wide ? kOcWideTile16 : sh.oc_vn;
  const int SW = stride == 1 ? OW + 2 : IW, XS = stride == 1 ? padded_plane(OH, OW) : IH * IW;
  const std::string opts = "-DRP=" + std::to_string(rp) + " -DVN=" + std::to_string(vn) + " -DW=" +
                           std::to_string(OW) + " -DS=" + std::to_string(stride) + " -DSW=" + std::to_string(SW);
  // Stride 2 from rows of at least kOcPrefetchMinSW floats: the input prefetched kOcPrefetchCols
  // columns ahead (cl/conv_ocvec_cpu.cl, PFX); 8-float devices only (AVX-512 Xeon, 8 x 2 tiles: c32
  // 257^2 0.81-0.87, c64 129^2 1.00, c128 65^2 1.03; 4 x 4 tiles on 257^2 inputs 0.97-1.04).
  const std::string pfx = rt.simd() == 8 && stride == 2 && SW >= kOcPrefetchMinSW
                              ? " -DPFX=" + std::to_string(kOcPrefetchCols)
                              : "";
  const int OB = int(ceil_div(size_t(OUTC), 16 * vn));
  BufferPtr wpk = rt.alloc(size_t(OB) * INC * 9 * 16 * vn * sizeof(float));
  // work-items (16 k's of the forward weight, ob) or (ob, in channel of the transposed one)
  const size_t kb = ceil_div(size_t(INC) * 9, 16);
  launch(rt.kernel("conv_ocvec_cpu", "pack_w_oc", opts), {flip ? size_t(OB) : kb, flip ? size_t(INC) : size_t(OB)},
         {1, 1}, INC, OUTC, flip, w, wpk->mem());
  tag_conv(N, INC, OUTC, OH, OW, flip == 1 ? " bwd_data" : stride == 2 ? " s2" : "");
  if (stride == 1 && rt.simd() == 8 && OH * OW >= kOcImgMinPixels && OH * OW <= kOcImgMaxPixels) {
    launch(rt.kernel("conv_ocvec_cpu", "conv3x3_oc_img", opts + " -DNT=" + std::to_string(OH * OW / rp)),
           {size_t(OB), size_t(N)}, {1, 1}, INC, OUTC, OH, XS, xp, wpk->mem(), out);
    return;
  }
  launch(rt.kernel("conv_ocvec_cpu", "conv3x3_oc", opts + pfx), {size_t(OH) * OW / rp, size_t(OB), size_t(N)},
         {1, 1, 1}, INC, OUTC, OH, XS, xp, wpk->mem(), out);
}

// The input gradient of a stride-2, pad-0 3x3 convolution (conv3x3t_s2_oc; G's upsampling
// transposed convolutions are the same pass) instead of GEMM + col2im, for gradients of at most
// kOcS2tMaxC channels (8 floats: rows too short for conv3x3t_s2_px, host/conv_s2t_cpu.cpp). GFLOP/s
// against GEMM + col2im (batch 4, 2 alternations): c32 -> 64 257^2 148-151 -> 172-175, c64 ->
// 128 129^2 182-184 -> 208-212; from 128 channels slower (c128 -> 256 65^2 224-228 -> 202-210,
// c512 17^2 167-171 -> 130-137). 16 x 16 tiles were slower. At 16 floats tiles of 12 pixels x 2
// vectors (AVX-512 Xeon, speed ratios against 8 x 2: c32 257^2 1.01-1.03, c64 129^2 1.07-1.12;
// 14 x 2 0.67-0.80, 6 x 2 0.89-0.94, 4 x 4 0.43-0.75); from 128 channels still GEMM (c512 17^2 0.84).
constexpr int kOcS2tMaxC = 64, kOcS2tPixels16 = 12;
constexpr int kOcS2tTilesPerItem = 16;  // tiles of a row per work-item: 1.02-1.08x one tile's (batch 4)
bool oc_s2t_applies(const ConvDesc& d) {
  const int mode = oc_mode().load();
  return mode != 0 && d.pad == 0 && (mode == 2 || d.C <= kOcS2tMaxC);
}
void conv3x3t_s2_oc(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  auto& rt = Runtime::get();
  BufferPtr gyb = bordered(d.N * d.O, d.OH, d.OW, 1, d.OH, d.OW, gy);
  const Shape& sh = shape();
  const int rp = rt.simd() == 16 ? kOcS2tPixels16 : sh.oc_rp, vn = sh.oc_vn;
  const std::string opts =
      "-DRP=" + std::to_string(rp) + " -DVN=" + std::to_string(vn) + " -DSW=" + std::to_string(d.OW + 2);
  const int CB = int(ceil_div(size_t(d.C), 16 * vn));
  BufferPtr wpk = rt.alloc(size_t(CB) * d.O * 9 * 16 * vn * sizeof(float));
  launch(rt.kernel("conv_ocvec_cpu", "pack_w_oc", opts), {size_t(CB), size_t(d.O)}, {1, 1}, d.O, d.C, 1, w, wpk->mem());
  tag_conv(d.N, d.O, d.C, d.OH, d.OW, " bwd_data s2");
  const int tpr = int(ceil_div(size_t(d.W), rp)), tpw = std::min(tpr, kOcS2tTilesPerItem);
  launch(rt.kernel("conv_ocvec_cpu", "conv3x3t_s2_oc", opts),
         {size_t(d.H) * ceil_div(size_t(tpr), size_t(tpw)), size_t(CB), size_t(d.N)}, {1, 1, 1}, d.C, d.O, d.H, d.W,
         padded_plane(d.OH, d.OW), tpw, gyb->mem(), wpk->mem(), gx);
}

// out[N][OUTC][H][W] = sum over the 3x3 window of xp (from bordered(), for an H x W output);
// flip: w is (INC, OUTC, 3, 3), transposed and flipped.
// opts / wpad / XS select the build and layout: stride 1 (options(), W + 2, padded_plane) or
// stride 2 (options_s2(), W + 1, 4 * phase_plane).
// rows_pad 0 or 1 (stride 1, see rows_in_place): xp is the unbordered input of that pad instead,
// read in place, which saves the bordered copy (a full pass over the input).
void conv3x3_bordered(int N, int INC, int OUTC, int H, int W, cl_mem xp, cl_mem w, int flip, cl_mem out,
                      const std::string& opts = options(), int wpad = 2, int XS = 0, int rows_pad = -1) {
  auto& rt = Runtime::get();
  cl_kernel kcv = rt.kernel("conv_direct_cpu", rows_pad >= 0 ? "conv3x3_rows" : "conv3x3", opts);
  const int Wp = W + wpad;
  if (XS == 0) XS = padded_plane(H, W);
  const Shape& sh = shape();
  const int ro = wpad == 1 ? sh.ro_s2 : sh.ro, seg = sh.seg();
  const int OB = int(ceil_div(size_t(OUTC), ro));
  // Segments along rows (whole-vector stores) unless the row tails waste more lanes than the
  // discarded border columns of flattened segments (e.g. W = 33: 52 % vs 95 % useful).
  const int nsegrow = int(ceil_div(size_t(W), seg));
  const double row_use = double(W) / double(nsegrow * seg);
  const double flat_use = double(H) * W / double(round_up(size_t(H) * Wp, seg));
  const int rowmode = rows_pad >= 0 || (W >= seg && row_use >= flat_use);
  const size_t S = rowmode ? size_t(H) * nsegrow : ceil_div(size_t(H) * Wp, seg);
  // Out-channel blocks in groups whose weights fit the L2 budget: a group's weights stay in cache
  // while the input streams through once (the out-channel block is the fastest id).
  const size_t block_bytes = size_t(ro) * INC * 9 * sizeof(float);
  const int ngroups = int(ceil_div(size_t(OB), std::max<size_t>(1, kL2Budget / block_bytes)));
  const int G = int(ceil_div(size_t(OB), size_t(ngroups)));
  // Forward over many pixels, stride 2 or few in channels: weights packed per out-channel block
  // (pack_w; the pack pass is then a small fraction of the work). Measured against the in-place
  // weights over several runs on a noisy machine: stride 1 c32 at 256^2 +7..34 %, c64 and c128
  // even or slower, backward data even; stride 2 (batch 4) c32 -> 64 0..+19 %, c64 -> 128
  // +6..22 %, c128 -> 256 +1..13 %; few pixels (c512 at 8^2 and 4^2) much slower (the pack pass).
  BufferPtr wpk;
  if (flip == 0 && (wpad == 1 || INC <= kPackMaxInC) && long(N) * H * W >= kPackMinPixels) {
    wpk = rt.alloc(size_t(OB) * INC * 9 * ro * sizeof(float));
    launch(rt.kernel("conv_direct_cpu", "pack_w", opts), {size_t(OB), size_t(INC)}, {1, 1}, INC, OUTC, w,
           wpk->mem());
    w = wpk->mem(), flip = 2;
  }
  tag_conv(N, INC, OUTC, H, W, flip == 1 ? " bwd_data" : wpad == 1 ? " s2" : "");
  // segments per work-item: at least ~kMinCiPerItem in-channel passes of work each
  // (stride 1 only: measured slower for the stride-2 build, e.g. 32 -> 64 at 257^2: 55 vs 103 GFLOP/s)
  const int spw = wpad == 1 ? 1 : int(std::max<size_t>(1, std::min<size_t>(S, ceil_div(kMinCiPerItem, size_t(INC)))));
  if (rows_pad >= 0) {
    BufferPtr zrow = rt.alloc(64 * sizeof(float));  // the zero row above / below the image
    const float zero = 0.f;
    cl_check(clEnqueueFillBuffer(rt.queue(), zrow->mem(), &zero, sizeof(float), 0, 64 * sizeof(float), 0, nullptr,
                                 nullptr),
             "clEnqueueFillBuffer");
    launch(kcv, {size_t(G), ceil_div(S, size_t(spw)) * N, size_t(ngroups)}, {1, 1, 1}, INC, OUTC, H, W, rows_pad, G,
           int(S), spw, xp, zrow->mem(), w, flip, out);
    return;
  }
  launch(kcv, {size_t(G), ceil_div(S, size_t(spw)) * N, size_t(ngroups)}, {1, 1, 1}, INC, OUTC, H, W, XS, nsegrow, rowmode,
         G, int(S), spw, xp, w, flip, out, long(0));
}
// out (N, OUTC, H, W) = the stride-1 3x3 convolution of src (planes of SH x SW, zero-bordered by
// spad on each side, so SH + 2 spad - 2 = H) with w (flip as in conv3x3_bordered), by Winograd
// F(4x4, 3x3) or F(2x2, 3x3) (wino_conv_kind); false (nothing queued) where the direct kernel is
// the faster one.
bool conv3x3_winograd(int N, int INC, int OUTC, int H, int W, cl_mem src, int SH, int SW, int spad, cl_mem w, int flip,
                      cl_mem out) {
  const int kind = wino_conv_kind(N, INC, H, W, spad);
  if (kind == 0) return false;
  const Shape& sh = shape();
  if (kind == 4) {
    const char* what = flip == 1 ? " bwd_data (Winograd 4x4)" : " (Winograd 4x4)";
    detail::conv3x3_winograd4({N, INC, OUTC, H, W, src, SH, SW, spad, w, flip, out, sh.wino4_ro, sh.wino4_vt,
                               kWinoItems, [&] { tag_conv(N, INC, OUTC, H, W, what); }});
    return true;
  }
  auto& rt = Runtime::get();
  const int TH = H / 2, TW = W / 2;
  BufferPtr xq = phase_split(N * INC, SH, SW, spad, TH, TW, src);
  const int PQ = phase_plane(TH, TW);
  const int OBN = int(ceil_div(size_t(OUTC), sh.wino_ro));
  const detail::WinoJobs j = detail::wino_jobs(N, TH, TW, sh.wino_vt, OBN, kWinoItems, false);
  const int TB = 16 * sh.wino_vt;
  BufferPtr up = rt.alloc(size_t(16) * OBN * INC * sh.wino_ro * sizeof(float));
  launch(rt.kernel("conv_wino_cpu", "wino_weights", options_wino()), {size_t(OBN), size_t(INC)}, {1, 1}, INC, OUTC,
         OBN, flip, w, up->mem());
  BufferPtr scratch = rt.alloc(j.items * size_t(16) * (size_t(INC) + sh.wino_ro) * TB * sizeof(float));
  tag_conv(N, INC, OUTC, H, W, flip == 1 ? " bwd_data (Winograd)" : " (Winograd)");
  launch(rt.kernel("conv_wino_cpu", "wino_fwd", options_wino()), {j.items}, {1}, INC, OUTC, TH, TW, PQ, j.nblk,
         int(j.jobs), OBN, j.rowmode, j.nvr, j.nobg, xq->mem(), up->mem(), scratch->mem(), out);
  return true;
}

// gw (O, C, 3, 3) = the weight gradient of a stride-1 3x3 convolution (x: N x C x d.H x d.W, pad
// 0 or 1; gy: N x O x OH x OW) by Winograd: V = B^T d B of the input tiles and GY = A gy A^T of the
// output-gradient tiles, written per chunk of images, M_xi = GY_xi V_xi^T (one batched GEMM
// over the 16 xi, accumulated over chunks), gw = G^T M G. Only for OW a multiple of 32 (whole
// 16-tile vectors along tile rows); false (nothing queued) where the direct kernel is faster.
bool conv3x3_winograd_weight_grad(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw) {
  const int N = d.N, C = d.C, O = d.O, H = d.OH, W = d.OW;
  if (wino4_grad_applies(N, C, O, H, W)) {
    const size_t items = size_t(std::max(1, Runtime::get().info().compute_units));
    detail::conv3x3_winograd4_weight_grad({N, C, O, H, W, x, d.H, d.W, d.pad, gy, gw, shape().wino4g_ro, 0,
                                           items, [&] { tag_conv(N, C, O, H, W, " bwd_w (Winograd 4x4)"); }});
    return true;
  }
  if (!wino_grad_applies(N, C, O, H, W)) return false;
  auto& rt = Runtime::get();
  const int TH = H / 2, TW = W / 2;
  BufferPtr xq = phase_split(N * C, d.H, d.W, d.pad, TH, TW, x);
  const int PQ = phase_plane(TH, TW);
  const long tpi = long(TH) * TW;  // tiles per image
  const size_t per_image = size_t(16) * (C + O) * tpi * sizeof(float);
  const size_t nchunks = ceil_div(size_t(N), std::max<size_t>(1, std::min<size_t>(N, kWinoGradChunkBytes / per_image)));
  const int ncs = int(ceil_div(size_t(N), nchunks));  // images per chunk
  BufferPtr V = rt.alloc(size_t(16) * C * ncs * tpi * sizeof(float));
  BufferPtr GY = rt.alloc(size_t(16) * O * ncs * tpi * sizeof(float));
  BufferPtr M = rt.alloc(size_t(16) * O * C * sizeof(float));
  const std::string& opts = options_wino();
  for (int n0 = 0; n0 < N; n0 += ncs) {
    const int nn = std::min(ncs, N - n0);
    const long T = nn * tpi;
    launch(rt.kernel("conv_wino_cpu", "wino_input_tiles", opts), {size_t(C), size_t(nn)}, {1, 1}, C, TH, TW, PQ, n0,
           T, xq->mem(), V->mem());
    launch(rt.kernel("conv_wino_cpu", "wino_grad_tiles", opts), {size_t(O), size_t(nn)}, {1, 1}, O, TH, TW, n0, T, gy,
           GY->mem());
    GemmDesc g;
    g.tb = true, g.M = O, g.N = C, g.K = int(T), g.lda = int(T), g.ldb = int(T), g.ldc = C;
    g.batch = 16, g.strideA = long(O) * T, g.strideB = long(C) * T, g.strideC = long(O) * C;
    g.beta = n0 == 0 ? 0.f : 1.f;
    gemm_cpu(g, GY->mem(), V->mem(), M->mem());
  }
  launch(rt.kernel("conv_wino_cpu", "wino_weight_grad_out", opts), {size_t(C), size_t(O)}, {1, 1}, O, C, M->mem(), gw);
  return true;
}

// gw = sum over images and output pixels of gy x the 3x3 taps of xp (bordered or phase-split,
// plane stride XS, row stride OW + wpad; build opts), for an OH x OW output.
void conv3x3_weight_grad(const ConvDesc& d, cl_mem xp, int XS, int wpad, const std::string& opts, cl_mem gy, cl_mem gw) {
  auto& rt = Runtime::get();
  cl_kernel kil = rt.kernel("conv_direct_cpu", "interleave_rows", options());
  cl_kernel kbw = rt.kernel("conv_direct_cpu", rt.simd() == 8 ? "conv3x3_bwd_w8" : "conv3x3_bwd_w", opts);
  const int N = d.N, C = d.C, O = d.O, H = d.OH, W = d.OW, Wp = W + wpad;
  const int rw = shape().bw_rw;
  const int Lp = int(round_up(size_t(H) * Wp, 16));  // flattened gy plane, zero at ox >= W
  const int OB = int(ceil_div(size_t(O), rw));
  BufferPtr gyp = rt.alloc(size_t(N) * OB * rw * Lp * sizeof(float));  // rw rows interleaved per block
  launch(kil, {size_t(N) * OB}, {1}, O, OB, H, W, Wp, Lp, gy, gyp->mem());

  // Pixel chunks whose gy and x rows (all channels) take kBwdWChunkBytes; small planes group images.
  const int pch_max = std::max(256, int(kBwdWChunkBytes / (size_t(O + C) * sizeof(float))) / 16 * 16);
  const int pchunks = int(ceil_div(size_t(Lp), size_t(pch_max)));
  const int pch = int(round_up(ceil_div(size_t(Lp), size_t(pchunks)), 16));
  const int ipc = pchunks == 1 ? std::max(1, std::min(N, pch_max / Lp)) : 1;
  const int ngroups = int(ceil_div(size_t(N), size_t(ipc)));
  const int nchunks = ngroups * pchunks;
  const long steps_per_c = long(ipc) * (pch / 16);
  const int cc = int(std::min<long>(C, std::max<long>(1, (kMinStepsPerItem + steps_per_c - 1) / steps_per_c)));
  const size_t len = size_t(O) * C * 9;
  BufferPtr part;
  if (nchunks > 1) part = rt.alloc(size_t(nchunks) * len * sizeof(float));
  tag_conv(N, C, O, H, W, wpad == 1 ? " s2" : "");
  launch(kbw, {ceil_div(size_t(O), rw), ceil_div(size_t(C), size_t(cc)), size_t(nchunks)}, {1, 1, 1}, N, C, O, W, XS, Lp, ipc,
         pch, pchunks, cc, xp, gyp->mem(), nchunks > 1 ? part->mem() : gw);
  if (nchunks > 1) detail::sum_partials(int(len), nchunks, part->mem(), gw);
}
}  // namespace

namespace detail {
void sum_partials(int len, int nparts, cl_mem part, cl_mem out) {
  launch(Runtime::get().kernel("conv_direct_cpu", "reduce_partials", options()), {ceil_div(size_t(len), 16)}, {1}, len,
         nparts, part, out, long(0));
}
BufferPtr conv3x3_bordered_copy(int planes, int SH, int SW, int off, int OH, int OW, cl_mem src) {
  return bordered(planes, SH, SW, off, OH, OW, src);
}
int conv3x3_bordered_stride(int OH, int OW) { return padded_plane(OH, OW); }
BufferPtr conv3x3_phase_split(int planes, int H, int W, int pad, int OH, int OW, cl_mem src) {
  return phase_split(planes, H, W, pad, OH, OW, src);
}
int set_conv_winograd(int mode) { return winograd_mode().exchange(mode); }
int set_conv_rows(int mode) { return rows_mode().exchange(mode); }
int set_conv_oc(int mode) { return oc_mode().exchange(mode); }
bool conv_winograd_applies(const ConvDesc& d, int pass) {
  if (!is_direct_3x3(d)) return false;
  if (pass == 0) return wino_conv_kind(d.N, d.C, d.OH, d.OW, d.pad) != 0;
  if (pass == 1) return wino_conv_kind(d.N, d.O, d.H, d.W, 2 - d.pad) != 0;
  return wino4_grad_applies(d.N, d.C, d.O, d.OH, d.OW) || wino_grad_applies(d.N, d.C, d.O, d.OH, d.OW);
}
}  // namespace detail

bool conv2d_forward_direct_cpu(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y) {
  if (detail::conv3x3_wa_forward(d, x, w, y)) return true;
  if (is_direct_3x3(d, 2) && oc_s2_applies(d)) {  // x read in place
    conv3x3_oc(d.N, d.C, d.O, d.OH, d.OW, x, w, 0, y, 2, d.H, d.W);
    return true;
  }
  if (is_direct_3x3(d, 2)) {  // on the four phases of x, so every tap reads contiguous vectors
    BufferPtr xp = phase_split(d.N * d.C, d.H, d.W, d.pad, d.OH, d.OW, x);
    conv3x3_bordered(d.N, d.C, d.O, d.OH, d.OW, xp->mem(), w, 0, y, options_s2(), 1, 4 * phase_plane(d.OH, d.OW));
    return true;
  }
  if (!is_direct_3x3(d)) return false;
  if (conv3x3_winograd(d.N, d.C, d.O, d.OH, d.OW, x, d.H, d.W, d.pad, w, 0, y)) return true;
  if (oc_applies(d.N, d.C, d.OH, d.OW, shape().oc_fwd_min_n)) {
    BufferPtr xp = bordered(d.N * d.C, d.H, d.W, d.pad, d.OH, d.OW, x);
    conv3x3_oc(d.N, d.C, d.O, d.OH, d.OW, xp->mem(), w, 0, y);
    return true;
  }
  if (rows_in_place(d.C, d.H, d.W, d.OW)) {
    conv3x3_bordered(d.N, d.C, d.O, d.OH, d.OW, x, w, 0, y, options(), 2, 0, d.pad);
    return true;
  }
  BufferPtr xp = bordered(d.N * d.C, d.H, d.W, d.pad, d.OH, d.OW, x);
  conv3x3_bordered(d.N, d.C, d.O, d.OH, d.OW, xp->mem(), w, 0, y);
  return true;
}

bool conv2d_backward_data_direct_cpu(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  // Stride 2: few channels on the pixel-lane or out-channel kernel, 4 x 4 gy from 128 channels on
  // one GEMM over the images, the rest declined to GEMM + col2im per image (from 128 channels
  // faster than both kernels and than an earlier phase kernel).
  if (is_direct_3x3(d, 2) && detail::conv3x3t_s2_px(d, gy, w, gx)) return true;
  if (is_direct_3x3(d, 2) && oc_s2t_applies(d)) return conv3x3t_s2_oc(d, gy, w, gx), true;
  if (is_direct_3x3(d, 2) && detail::conv3x3t_s2_small(d, gy, w, gx)) return true;
  if (!is_direct_3x3(d)) return false;
  // The adjoint of a 3x3 stride-1 convolution with pad p is the 3x3 convolution of gy bordered
  // by 2 - p zeros, with the weight transposed (c <-> o) and flipped; its output is H x W.
  if (conv3x3_winograd(d.N, d.O, d.C, d.H, d.W, gy, d.OH, d.OW, 2 - d.pad, w, 1, gx)) return true;
  if (detail::conv3x3_wa_backward_data(d, gy, w, gx)) return true;
  if (oc_applies(d.N, d.O, d.H, d.W)) {
    BufferPtr gp = bordered(d.N * d.O, d.OH, d.OW, 2 - d.pad, d.H, d.W, gy);
    conv3x3_oc(d.N, d.O, d.C, d.H, d.W, gp->mem(), w, 1, gx);
    return true;
  }
  if (d.pad == 1 && rows_in_place(d.O, d.OH, d.OW, d.W)) {  // the adjoint of "same" is "same"
    conv3x3_bordered(d.N, d.O, d.C, d.H, d.W, gy, w, 1, gx, options(), 2, 0, 1);
    return true;
  }
  BufferPtr gp = bordered(d.N * d.O, d.OH, d.OW, 2 - d.pad, d.H, d.W, gy);
  conv3x3_bordered(d.N, d.O, d.C, d.H, d.W, gp->mem(), w, 1, gx);
  return true;
}

bool conv2d_backward_weight_direct_cpu(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw) {
  if (!is_direct_3x3(d) && !is_direct_3x3(d, 2)) return false;
  if (d.stride == 1 && conv3x3_winograd_weight_grad(d, x, gy, gw)) return true;
  if (d.stride == 2 && detail::conv3x3_s2_weight_grad_oc(d, x, gy, gw)) return true;
  auto& rt = Runtime::get();
  if (d.OH * d.OW <= kSmallPlane && (d.pad == 1 || d.stride == 2)) {
    // Small planes: one GEMM over all images, gw (O x 9C) = gy (O x N*OH*OW) * colT (N*OH*OW x 9C);
    // stride 2 against a GEMM per image on im2col_rows: c512 9^2 b1 / 4 / 18 1.41 / 1.50 / 1.97.
    const int P = d.OH * d.OW, NP = d.N * P, K9 = d.C * 9;
    BufferPtr colT = rt.alloc(size_t(NP) * K9 * sizeof(float));
    launch(rt.kernel("conv_direct_cpu", "im2col_t", options()), {size_t(P), size_t(d.N)}, {1, 1}, d.C, d.H, d.W, d.OW,
           d.stride, d.pad, x, colT->mem());
    BufferPtr g2 = rt.alloc(size_t(d.O) * NP * sizeof(float));
    launch(rt.kernel("conv", "gather_channels"), {size_t(d.O), size_t(d.N)}, {1, 1}, d.O, P, d.N, gy, g2->mem());
    GemmDesc g;
    g.M = d.O, g.N = K9, g.K = NP, g.lda = NP, g.ldb = K9, g.ldc = K9;
    gemm_cpu(g, g2->mem(), colT->mem(), gw);
    return true;
  }
  if (d.stride == 2) {
    BufferPtr xp = phase_split(d.N * d.C, d.H, d.W, d.pad, d.OH, d.OW, x);
    conv3x3_weight_grad(d, xp->mem(), 4 * phase_plane(d.OH, d.OW), 1, options_s2(), gy, gw);
    return true;
  }
  // In output coordinates (H x W = OH x OW) both pads are the "same" problem on a bordered x.
  BufferPtr xp = bordered(d.N * d.C, d.H, d.W, d.pad, d.OH, d.OW, x);
  conv3x3_weight_grad(d, xp->mem(), padded_plane(d.OH, d.OW), 2, options(), gy, gw);
  return true;
}

}  // namespace semm
