// CPU-shaped direct 3x3 stride-1 convolutions with zero pad 1 or 0 (kernels: cl/conv_direct_cpu.cl; one build,
// -DRO -DVN, work-group size 1 everywhere). Every other case returns false and the caller falls
// back to im2col + GEMM. Nothing here waits: scratch buffers stay referenced until their
// kernels are enqueued (the queue is in order).
#include <algorithm>
#include <string>
#include <vector>

#include "host/conv_raw.h"
#include "host/gemm.h"

namespace semm {

namespace {
constexpr int kRO = 8;                         // out channels per work-item (forward / backward data)
constexpr int kVN = 2;                         // float16 vectors per work-item along the row
constexpr int kSEG = 16 * kVN;                 // output positions per work-item
constexpr int kRW = 3;                         // out channels per backward-weight work-item
constexpr size_t kL2Budget = size_t(1) << 20;  // bytes a core keeps hot across work-items
constexpr long kMinStepsPerItem = 400;         // backward weight: 16-pixel steps per work-item
constexpr int kSmallPlane = 256;               // backward weight on planes up to this many pixels: GEMM

const std::string& options() {
  static const std::string o = "-DRO=" + std::to_string(kRO) + " -DVN=" + std::to_string(kVN);
  return o;
}
size_t cdiv(size_t a, size_t b) { return (a + b - 1) / b; }
// 3x3 stride 1 with zero padding 1 ("same") or 0 ("valid", e.g. after an explicit reflection pad).
bool is_direct_3x3(const ConvDesc& d) {
  return d.kh == 3 && d.kw == 3 && d.stride == 1 && (d.pad == 0 || d.pad == 1) && d.N > 0 && d.C > 0 && d.O > 0 &&
         d.OH > 0 && d.OW > 0;
}
// Plane stride of the zero-bordered copy for an H x W output: (H+2) x (W+2) plus slack for the
// over-reads of the last segment / pixel vector (see the .cl).
int padded_plane(int H, int W) { return int(round_up(size_t(H + 2) * (W + 2) + kSEG + 16, 16)); }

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

// out[N][OUTC][H][W] = sum over the 3x3 window of xp (from bordered(), for an H x W output);
// flip: w is (INC, OUTC, 3, 3), transposed and flipped.
void conv3x3_bordered(int N, int INC, int OUTC, int H, int W, cl_mem xp, cl_mem w, int flip, cl_mem out) {
  auto& rt = Runtime::get();
  cl_kernel kcv = rt.kernel("conv_direct_cpu", "conv3x3", options());
  const int Wp = W + 2, XS = padded_plane(H, W);
  const int OB = int(cdiv(size_t(OUTC), kRO));
  const int rowmode = W >= kSEG;
  const int nsegrow = int(cdiv(size_t(W), kSEG));
  const size_t S = rowmode ? size_t(H) * nsegrow : cdiv(size_t(H) * Wp, kSEG);
  // Weights that fit in L2 stay there while the input streams (out-channel block fastest);
  // otherwise a block's weights stay while its segments run.
  const int ofirst = size_t(OUTC) * INC * 9 * sizeof(float) <= kL2Budget;
  std::vector<size_t> g =
      ofirst ? std::vector<size_t>{size_t(OB), S, size_t(N)} : std::vector<size_t>{S * N, size_t(OB), 1};
  launch(kcv, g, {1, 1, 1}, INC, OUTC, H, W, XS, nsegrow, rowmode, ofirst, int(S), xp, w, flip, out, long(0));
}
}  // namespace

bool conv2d_forward_direct_cpu(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y) {
  if (!is_direct_3x3(d)) return false;
  BufferPtr xp = bordered(d.N * d.C, d.H, d.W, d.pad, d.OH, d.OW, x);
  conv3x3_bordered(d.N, d.C, d.O, d.OH, d.OW, xp->mem(), w, 0, y);
  return true;
}

bool conv2d_backward_data_direct_cpu(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  if (!is_direct_3x3(d)) return false;
  // The adjoint of a 3x3 stride-1 convolution with pad p is the 3x3 convolution of gy bordered
  // by 2 - p zeros, with the weight transposed (c <-> o) and flipped; its output is H x W.
  BufferPtr gp = bordered(d.N * d.O, d.OH, d.OW, 2 - d.pad, d.H, d.W, gy);
  conv3x3_bordered(d.N, d.O, d.C, d.H, d.W, gp->mem(), w, 1, gx);
  return true;
}

bool conv2d_backward_weight_direct_cpu(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw) {
  if (!is_direct_3x3(d)) return false;
  auto& rt = Runtime::get();
  if (d.OH * d.OW <= kSmallPlane && d.pad == 1) {  // (im2col_t builds "same" columns only)
    // Small planes: too few pixels per image for the pixel-vectorised kernel, so run one GEMM
    // over all images: gw (O x 9C) = gy (O x N*HW) * colT (N*HW x 9C).
    const int P = d.H * d.W, NP = d.N * P, K9 = d.C * 9;
    BufferPtr colT = rt.alloc(size_t(NP) * K9 * sizeof(float));
    launch(rt.kernel("conv_direct_cpu", "im2col_t", options()), {size_t(P), size_t(d.N)}, {1, 1}, d.C, d.H, d.W, x,
           colT->mem());
    BufferPtr g2 = rt.alloc(size_t(d.O) * NP * sizeof(float));
    launch(rt.kernel("conv_direct_cpu", "gather_channels", options()), {size_t(d.O), size_t(d.N)}, {1, 1}, d.O, P, d.N,
           gy, g2->mem());
    GemmDesc g;
    g.M = d.O, g.N = K9, g.K = NP, g.lda = NP, g.ldb = K9, g.ldc = K9;
    gemm_cpu(g, g2->mem(), colT->mem(), gw);
    return true;
  }
  cl_kernel krp = rt.kernel("conv_direct_cpu", "repitch", options());
  cl_kernel kbw = rt.kernel("conv_direct_cpu", "conv3x3_bwd_w", options());
  cl_kernel krd = rt.kernel("conv_direct_cpu", "reduce_partials", options());
  // In output coordinates (H x W = OH x OW) both pads are the "same" problem on a bordered x.
  const int N = d.N, C = d.C, O = d.O, H = d.OH, W = d.OW, Wp = W + 2;
  const int XS = padded_plane(H, W);
  const int Lp = int(round_up(size_t(H) * Wp, 16));  // flattened gy plane, zero at ox >= W
  BufferPtr xp = bordered(N * C, d.H, d.W, d.pad, H, W, x);
  BufferPtr gyp = rt.alloc(size_t(N) * O * Lp * sizeof(float));
  launch(krp, {size_t(N) * O}, {1}, H, W, 0, 0, Wp, Lp, gy, long(0), gyp->mem());

  // Pixel chunks whose gy and x rows (all channels) fit the L2 budget; small planes group images.
  const int pch_max = std::max(256, int(kL2Budget / (size_t(O + C) * sizeof(float))) / 16 * 16);
  const int pchunks = int(cdiv(size_t(Lp), size_t(pch_max)));
  const int pch = int(round_up(cdiv(size_t(Lp), size_t(pchunks)), 16));
  const int ipc = pchunks == 1 ? std::max(1, std::min(N, pch_max / Lp)) : 1;
  const int ngroups = int(cdiv(size_t(N), size_t(ipc)));
  const int nchunks = ngroups * pchunks;
  const long steps_per_c = long(ipc) * (pch / 16);
  const int cc = int(std::min<long>(C, std::max<long>(1, (kMinStepsPerItem + steps_per_c - 1) / steps_per_c)));
  const size_t len = size_t(O) * C * 9;
  BufferPtr part;
  if (nchunks > 1) part = rt.alloc(size_t(nchunks) * len * sizeof(float));
  launch(kbw, {cdiv(size_t(O), kRW), cdiv(size_t(C), size_t(cc)), size_t(nchunks)}, {1, 1, 1}, N, C, O, W, XS, Lp, ipc,
         pch, pchunks, cc, xp->mem(), gyp->mem(), nchunks > 1 ? part->mem() : gw);
  if (nchunks > 1) launch(krd, {cdiv(len, 16)}, {1}, int(len), nchunks, part->mem(), gw, long(0));
  return true;
}

}  // namespace semm
