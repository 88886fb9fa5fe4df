// Raw (non-differentiable) 2-D convolution primitives on device buffers, NCHW, zero padding,
// PyTorch cross-correlation semantics. The differentiable conv2d / conv_transpose2d /
// conv2d_weight_grad ops are built from exactly these three.
#pragma once
#include <cstdlib>
#include <functional>

#include "host/runtime.h"

namespace semm {

struct ConvDesc {
  int N = 0, C = 0, H = 0, W = 0;  // input
  int O = 0, kh = 0, kw = 0;       // weight (O, C, kh, kw)
  int stride = 1, pad = 0;         // symmetric zero padding
  int OH = 0, OW = 0;              // output; OH = (H + 2*pad - kh) / stride + 1
};
ConvDesc make_conv_desc(int N, int C, int H, int W, int O, int kh, int kw, int stride, int pad);

// y[N,O,OH,OW] = conv(x[N,C,H,W], w[O,C,kh,kw])
void conv2d_forward_raw(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y);
// gx[N,C,H,W] = adjoint of the forward w.r.t. x applied to gy[N,O,OH,OW] (a transposed convolution)
void conv2d_backward_data_raw(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx);
// gw[O,C,kh,kw] = sum_n gy_n (x) x_n   (adjoint w.r.t. the weight)
void conv2d_backward_weight_raw(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw);

// Fast CPU-shaped direct kernels (cl/conv_direct_cpu.cl). Each returns false when it does not
// handle the case (then the caller falls back to im2col + GEMM).
bool conv2d_forward_direct_cpu(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y);
bool conv2d_backward_data_direct_cpu(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx);
bool conv2d_backward_weight_direct_cpu(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw);
// 3x3 kernels: stride 1 with zero pad 1 or 0 for all three; stride 2 (pad 1 or 0) for the
// forward and the weight gradient, pad 0 for the input gradient of at most 64 channels; from 128
// channels 4 x 4 gy planes on 16-float devices (one GEMM over the images), the rest declined to
// GEMM + col2im.

// The layout passes around those kernels, exposed for bench_kernels (memory-bound cases).
namespace detail {
// The start value of a kernel-choice switch that an environment variable turns off: 0 when `var`
// is "0", else 1 (the default choice).
inline int env_switch(const char* var) {
  const char* e = std::getenv(var);
  return e && e[0] == '0' && e[1] == '\0' ? 0 : 1;
}
// zero-bordered copy of `planes` SH x SW planes for an OH x OW stride-1 3x3 output (offset off)
BufferPtr conv3x3_bordered_copy(int planes, int SH, int SW, int off, int OH, int OW, cl_mem src);
// ... its plane stride (floats; slack after the last row for over-reads of up to 32 floats)
int conv3x3_bordered_stride(int OH, int OW);
// the four phases of each H x W plane for an OH x OW stride-2 3x3 output (zero pad 0 or 1)
BufferPtr conv3x3_phase_split(int planes, int H, int W, int pad, int OH, int OW, cl_mem src);
// Winograd for the stride-1 3x3 passes: 0 never (as SEMM_WINOGRAD=0), 1 F(4x4) or F(2x2) where
// faster than the direct kernel (the default), 2 F(2x2) wherever it applies (even output sizes),
// 3 F(4x4) wherever it applies (sizes multiples of 4), 4 as 1 with F(2x2) only; returns the
// previous mode
int set_conv_winograd(int mode);
// stride-1 direct kernels on whole-vector rows: 1 read the input in place (the default), 0 always
// from a zero-bordered copy (as SEMM_CONV_ROWS=0); returns the previous mode
int set_conv_rows(int mode);
// stride-1 forward / backward data on small images vectorised along out channels: 0 never (as
// SEMM_CONV_OC=0), 1 from enough pixels (the default), 2 wherever the shape allows; returns the previous mode
int set_conv_oc(int mode);
// whether the current mode runs pass 0 (forward), 1 (backward data) or 2 (weight gradient) of d
// on the Winograd kernels
bool conv_winograd_applies(const ConvDesc& d, int pass);
// The jobs of a Winograd launch over N images of TH x TW tiles: vectors of 16 tiles along tile
// rows (rowmode, nvr per row) or over the flattened tile plane (dense: TH x TW; otherwise with a
// garbage lane per row), nblk jobs of vt vectors per image, the OBN out-channel blocks split into
// nobg groups where there are few jobs, `items` work-items
struct WinoJobs {
  int rowmode, nvr, nblk, nobg;
  size_t jobs, items;
};
WinoJobs wino_jobs(int N, int TH, int TW, int vt, int OBN, size_t max_items, bool dense);
// out (N, OUTC, H, W) = the stride-1 3x3 convolution by Winograd F(4x4, 3x3) (host/conv_wino4_cpu.cpp)
// of src (planes of SH x SW, zero-bordered by spad <= 2 on each side, so SH + 2 spad - 2 = H), H and
// W multiples of 4, with w ((OUTC, INC, 3, 3); flip: (INC, OUTC, 3, 3) rotated by 180 degrees, the
// input gradient), register block ro out channels x vt vectors of 16 tiles, over `items` persistent
// work-items; tag (if set) runs just before the main launch (SEMM_PROFILE=2 labels)
struct Wino4Args {
  int N, INC, OUTC, H, W;
  cl_mem src;
  int SH, SW, spad;
  cl_mem w;
  int flip;
  cl_mem out;
  int ro, vt;
  size_t items;
  std::function<void()> tag;
};
void conv3x3_winograd4(const Wino4Args& a);
// gw (O, C, 3, 3) = the weight gradient of a stride-1 3x3 convolution by Winograd F(4x4, 3x3)
// (cl/conv_wino4_grad_cpu.cl) of x (N x C planes of SH x SW, zero pad 0 or 1) and gy (N x O x H x
// W, H a multiple of 4 and W of 16): register block ro out channels x 16 in channels, jobs of tb
// tiles (a multiple of 16; 0: the default) over at most `items` work-items
struct Wino4GradArgs {
  int N, C, O, H, W;
  cl_mem x;
  int SH, SW, pad;
  cl_mem gy, gw;
  int ro, tb;
  size_t items;
  std::function<void()> tag;
};
void conv3x3_winograd4_weight_grad(const Wino4GradArgs& a);
// gx (N, C, H, W) = the input gradient of a stride-2, pad-0 3x3 convolution (H = 2 OH + 1 or
// + 2, W likewise) by cl/conv_s2t_cpu.cl (pixels in the lanes) where the mode takes d; false
// otherwise
bool conv3x3t_s2_px(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx);
// ... mode 0 never (as SEMM_CONV_S2T=0), 1 few channels on wide images (the default), 2 every
// pad-0 case; returns the previous mode
int set_conv_s2t(int mode);
// gw (O, C, 3, 3) = the weight gradient of a stride-2, pad-0 3x3 convolution by cl/conv_s2w_cpu.cl
// (out channels in the lanes, 16-float devices) where the mode takes d; false otherwise. Mode 0
// never (as SEMM_CONV_S2W=0), 1 few channels on large planes (the default), 2 every pad-0 case.
bool conv3x3_s2_weight_grad_oc(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw);
int set_conv_s2w(int mode);
// out[i] = sum over j < nparts of part[j * len + i]
void sum_partials(int len, int nparts, cl_mem part, cl_mem out);
// The 3x3 forward (stride 1 or 2, zero pad 0 or 1) and the stride-1 input gradient on small planes
// by cl/conv_wa_cpu.cl (a GEMM with the weights read in place) where the mode takes d; false otherwise
bool conv3x3_wa_forward(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y);
bool conv3x3_wa_backward_data(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx);
// ... mode 0 never (as SEMM_CONV_WA=0), 1 small planes (the default), 2 every plane of a
// multiple of 16 pixels; returns the previous mode
int set_conv_wa(int mode);
// gx (images n0 .. n0 + g - 1) = the adjoint of im2col applied to col (g x C*kh*kw x OH*OW), or
// with images_inner (CPU flavour) to col (C*kh*kw x g x OH*OW)
void col2im(const ConvDesc& d, cl_mem col, int n0, int g, cl_mem gx, bool images_inner = false);
// gx = the input gradient of a stride-2 3x3 convolution onto small gy planes (at most 256 pixels)
// as one GEMM over all images (gy gathered channel-major) and col2im, where the mode takes d;
// false otherwise. Mode 0 never (as SEMM_CONV_S2T_SMALL=0), 1 from 128 channels onto 4 x 4 gy
// planes on 16-float devices (the default), 2 every stride-2 case.
bool conv3x3t_s2_small(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx);
int set_conv_s2t_small(int mode);
}  // namespace detail

}  // namespace semm
