// GEMM-based convolution primitives (im2col / col2im + our GEMM). Images are processed in
// groups so the column buffer stays bounded; 1x1 stride-1 convolutions need no columns.
#include "host/conv_raw.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "host/gemm.h"
#include "host/ops.h"

namespace semm {

ConvDesc make_conv_desc(int N, int C, int H, int W, int O, int kh, int kw, int stride, int pad) {
  ConvDesc d;
  d.N = N, d.C = C, d.H = H, d.W = W, d.O = O, d.kh = kh, d.kw = kw, d.stride = stride, d.pad = pad;
  d.OH = (H + 2 * pad - kh) / stride + 1;
  d.OW = (W + 2 * pad - kw) / stride + 1;
  if (stride < 1 || pad < 0 || H + 2 * pad < kh || W + 2 * pad < kw)
    throw std::invalid_argument("conv2d: kernel " + std::to_string(kh) + "x" + std::to_string(kw) + " stride " +
                                std::to_string(stride) + " pad " + std::to_string(pad) + " does not fit input " +
                                std::to_string(H) + "x" + std::to_string(W));
  return d;
}

namespace {
bool pointwise(const ConvDesc& d) { return d.kh == 1 && d.kw == 1 && d.stride == 1 && d.pad == 0; }
long col_k(const ConvDesc& d) { return long(d.C) * d.kh * d.kw; }
long col_p(const ConvDesc& d) { return long(d.OH) * d.OW; }
// images per group: keep the column buffer near 64 MiB
int group_size(const ConvDesc& d) {
  long per = col_k(d) * col_p(d) * 4;
  return int(std::max<long>(1, std::min<long>(d.N, (64L << 20) / std::max<long>(per, 1))));
}

// CPU flavour: whole rows per work-item (streams); GPU flavour: one element per work-item.
size_t row_chunk(long rows, long row_len) {
  return size_t(std::max<long>(1, std::min<long>(std::max<long>(1, rows / 16), (16384 + row_len - 1) / row_len)));
}
bool cpu_rows() { return Runtime::get().flavor() == KernelFlavor::Cpu; }

void im2col(const ConvDesc& d, cl_mem x, int n0, int g, cl_mem col) {
  if (cpu_rows()) {
    long rows = long(g) * col_k(d) * d.OH;
    size_t chunk = row_chunk(rows, d.OW);
    launch(Runtime::get().kernel("conv", "im2col_rows"), {(size_t(rows) + chunk - 1) / chunk}, {1}, rows, int(chunk), x,
           long(n0), d.C, d.H, d.W, d.kh, d.kw, d.stride, d.pad, d.OH, d.OW, col);
    return;
  }
  long total = long(g) * col_k(d) * col_p(d);
  auto [global, local, chunk] = ops::detail::elementwise_launch(total);
  launch(Runtime::get().kernel("conv", "im2col"), {global}, {local}, total, chunk, x, long(n0), d.C, d.H, d.W, d.kh,
         d.kw, d.stride, d.pad, d.OH, d.OW, col);
}
bool use_direct() { return Runtime::get().flavor() == KernelFlavor::Cpu; }
}  // namespace

void detail::col2im(const ConvDesc& d, cl_mem col, int n0, int g, cl_mem gx, bool images_inner) {
  const long P = col_p(d);
  if (cpu_rows()) {
    long rows = long(g) * d.C * d.H;
    size_t chunk = row_chunk(rows, d.W * d.kh * d.kw);
    launch(Runtime::get().kernel("conv", "col2im_rows"), {(size_t(rows) + chunk - 1) / chunk}, {1}, rows, int(chunk), col,
           images_inner ? P : col_k(d) * P, images_inner ? g * P : P, long(n0), d.C, d.H, d.W, d.kh, d.kw, d.stride,
           d.pad, d.OH, d.OW, gx);
    return;
  }
  if (images_inner) throw std::logic_error("col2im: a (K, G, P) column layout needs the CPU flavour");
  long total = long(g) * d.C * d.H * d.W;
  auto [global, local, chunk] = ops::detail::elementwise_launch(total);
  launch(Runtime::get().kernel("conv", "col2im"), {global}, {local}, total, chunk, col, long(n0), d.C, d.H, d.W, d.kh,
         d.kw, d.stride, d.pad, d.OH, d.OW, gx);
}

void conv2d_forward_raw(const ConvDesc& d, cl_mem x, cl_mem w, cl_mem y) {
  if (use_direct() && conv2d_forward_direct_cpu(d, x, w, y)) return;
  const long K = col_k(d), P = col_p(d);
  GemmDesc g;
  g.M = d.O, g.N = int(P), g.K = int(K), g.lda = int(K), g.ldb = int(P), g.ldc = int(P);
  g.strideA = 0, g.strideB = K * P, g.strideC = long(d.O) * P;
  if (pointwise(d)) {
    g.batch = d.N;
    gemm(g, w, x, y);
    return;
  }
  const int G = group_size(d);
  BufferPtr col = Runtime::get().alloc(size_t(G) * K * P * 4);
  for (int n0 = 0; n0 < d.N; n0 += G) {
    int gs = std::min(G, d.N - n0);
    im2col(d, x, n0, gs, col->mem());
    g.batch = gs;
    g.offC = long(n0) * d.O * P;
    gemm(g, w, col->mem(), y);
  }
}

void conv2d_backward_data_raw(const ConvDesc& d, cl_mem gy, cl_mem w, cl_mem gx) {
  if (use_direct() && conv2d_backward_data_direct_cpu(d, gy, w, gx)) return;
  const long K = col_k(d), P = col_p(d);
  GemmDesc g;  // dcol (K, P) = W^T (K, O) x gy_n (O, P)
  g.ta = true, g.M = int(K), g.N = int(P), g.K = d.O, g.lda = int(K), g.ldb = int(P), g.ldc = int(P);
  g.strideA = 0, g.strideB = long(d.O) * P, g.strideC = K * P;
  if (pointwise(d)) {
    g.batch = d.N;
    gemm(g, w, gy, gx);
    return;
  }
  const int G = group_size(d);
  BufferPtr col = Runtime::get().alloc(size_t(G) * K * P * 4);
  for (int n0 = 0; n0 < d.N; n0 += G) {
    int gs = std::min(G, d.N - n0);
    g.batch = gs;
    g.offB = long(n0) * d.O * P;
    gemm(g, w, gy, col->mem());
    detail::col2im(d, col->mem(), n0, gs, gx);
  }
}

void conv2d_backward_weight_raw(const ConvDesc& d, cl_mem x, cl_mem gy, cl_mem gw) {
  if (use_direct() && conv2d_backward_weight_direct_cpu(d, x, gy, gw)) return;
  const long K = col_k(d), P = col_p(d);
  GemmDesc g;  // gw (O, K) += gy_n (O, P) x col_n^T (P, K)
  g.tb = true, g.M = d.O, g.N = int(K), g.K = int(P), g.lda = int(P), g.ldb = int(P), g.ldc = int(K);
  if (pointwise(d)) {
    for (int n = 0; n < d.N; ++n) {
      g.offA = long(n) * d.O * P, g.offB = long(n) * K * P, g.beta = n ? 1.f : 0.f;
      gemm(g, gy, x, gw);
    }
    return;
  }
  const int G = group_size(d);
  BufferPtr col = Runtime::get().alloc(size_t(G) * K * P * 4);
  for (int n0 = 0; n0 < d.N; n0 += G) {
    int gs = std::min(G, d.N - n0);
    im2col(d, x, n0, gs, col->mem());
    for (int j = 0; j < gs; ++j) {
      g.offA = long(n0 + j) * d.O * P, g.offB = long(j) * K * P, g.beta = (n0 + j) ? 1.f : 0.f;
      gemm(g, gy, col->mem(), gw);
    }
  }
}

}  // namespace semm
