// Differentiable tensor ops. Every op runs as OpenCL kernels and records its backward on the
// tape; backward rules are written with these same ops, so gradients are differentiable again.
#pragma once
#include <tuple>
#include <utility>
#include <vector>

#include "host/autograd.h"
#include "host/tensor.h"

namespace semm::ops {

// ---- elementwise (broadcasting over N, C and S = H*W: a size-1 axis broadcasts) -------------
Tensor add(const Tensor& a, const Tensor& b);
// alpha * a + beta * b in one pass (e.g. a residual sum scaled by 1/sqrt(2)).
Tensor lincomb(const Tensor& a, const Tensor& b, float alpha, float beta);
Tensor sub(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor div(const Tensor& a, const Tensor& b);
Tensor scale(const Tensor& x, float s);          // s * x
Tensor add_scalar(const Tensor& x, float s);     // x + s
Tensor affine(const Tensor& x, float a, float b);  // a * x + b
Tensor clamp(const Tensor& x, float lo, float hi);
Tensor sqrt(const Tensor& x);
Tensor rsqrt(const Tensor& x);
Tensor square(const Tensor& x);
Tensor abs(const Tensor& x);
Tensor softplus(const Tensor& x);  // log(1 + e^x), PyTorch's threshold 20
Tensor sigmoid(const Tensor& x);
Tensor exp(const Tensor& x);
Tensor log(const Tensor& x);

// ---- reductions ---------------------------------------------------------------------------
// Sums x down to `shape` (each axis equal or 1; the same rank as x, or fewer leading axes).
Tensor sum_to(const Tensor& x, const Shape& shape);
Tensor broadcast_to(const Tensor& x, const Shape& shape);
Tensor sum(const Tensor& x, const std::vector<int>& axes, bool keepdim = false);
Tensor mean(const Tensor& x, const std::vector<int>& axes, bool keepdim = false);
Tensor sum_all(const Tensor& x);   // shape {1}
Tensor mean_all(const Tensor& x);  // shape {1}

// ---- activations and normalisation ----------------------------------------------------------
// y = leaky_relu(x + bias[c], slope) * gain; bias (C) may be undefined. StyleGAN2's fused lrelu.
// noise (N or 1, 1, H, W), if defined, is added first, shared by the channels:
// bias_lrelu(add(x, noise), bias) in one pass, the same sums (StyleGAN2's noise injection).
Tensor bias_lrelu(const Tensor& x, const Tensor& bias, float slope = 0.2f, float gain = 1.4142135623730951f,
                  const Tensor& noise = Tensor());
// gy * (y > 0 ? gain : slope * gain): the leaky-ReLU backward, linear in gy (y is a constant).
Tensor lrelu_backward(const Tensor& gy, const Tensor& y, float slope, float gain);
// ... and its sums over each (n, c) plane, shape (N, C, 1, ...), from one pass (CPU flavour; the
// bias gradient of bias_lrelu)
std::pair<Tensor, Tensor> lrelu_backward_plane_sums(const Tensor& gy, const Tensor& y, float slope, float gain);
// x * rsqrt(sum over axis 1 of x^2 + eps)  (SEMM's util.normalize)
Tensor normalize_channels(const Tensor& x, float eps = 1e-8f);

// ---- dense ---------------------------------------------------------------------------------
// 2-D (M,K)x(K,N) or batched 3-D (B,M,K)x(B,K,N); ta / tb transpose the last two axes.
Tensor matmul(const Tensor& a, const Tensor& b, bool ta = false, bool tb = false);
// x (B, in), w (out, in), b (out) or undefined: x w^T + b
Tensor linear(const Tensor& x, const Tensor& w, const Tensor& b = Tensor());

// ---- convolution (PyTorch semantics; zero padding) -------------------------------------------
Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor& b = Tensor(), int stride = 1, int pad = 0);
// w is (in, out, k, k) as in torch.nn.functional.conv_transpose2d
Tensor conv_transpose2d(const Tensor& x, const Tensor& w, int stride = 1, int pad = 0, int output_padding = 0);
// d<gy, conv2d(x, W)>/dW for a weight of shape wshape
Tensor conv2d_weight_grad(const Tensor& x, const Tensor& gy, const Shape& wshape, int stride, int pad);

// ---- resampling and layout ------------------------------------------------------------------
// ReflectionPad2d((left, right, top, bottom)); edge pixel not repeated.
Tensor pad_reflect(const Tensor& x, int left, int right, int top, int bottom);
// upfirdn2d (StyleGAN2): zero-insert upsample, pad (negative crops), true convolution with the
// 2-D FIR kernel k (kh x kw, row-major host values), keep every down-th sample.
Tensor upfirdn2d(const Tensor& x, const std::vector<float>& k, int kh, int kw, int up, int down, int padx0,
                 int padx1, int pady0, int pady1);
// F.interpolate(scale_factor=2, mode='bilinear', align_corners=False)
Tensor upsample_bilinear2x(const Tensor& x);
Tensor concat(const std::vector<Tensor>& xs, int dim);  // dim 0 (N) or 1 (C)
Tensor narrow(const Tensor& x, int dim, int64_t start, int64_t length);  // dim 0 or 1
Tensor flip_w(const Tensor& x);
Tensor transpose01(const Tensor& x);
Tensor swap_pairs(const Tensor& x);  // rows 2p <-> 2p+1 (SEMM's swap of each pair)  // swaps axes 0 and 1 (e.g. conv weight (O,I,k,k) -> (I,O,k,k))
Tensor reshape(const Tensor& x, const Shape& shape);

// ---- losses ----------------------------------------------------------------------------------
Tensor l1_loss(const Tensor& a, const Tensor& b);  // mean |a - b|

namespace detail {
// {global, local, chunk} for an elementwise kernel over n elements on the current flavour.
std::tuple<size_t, size_t, int> elementwise_launch(long n);
// Raw, non-recording kernels used by several ops.
void unary_raw(int op, const Tensor& x, const Tensor& y, float a, float b);
Tensor unary_new(int op, const Tensor& x, float a, float b);
void fill_raw(const Tensor& y, float v);
// a += b in place (same shape; not recorded): for a tensor nothing else refers to
void add_into(const Tensor& a, const Tensor& b);
}  // namespace detail

}  // namespace semm::ops
