#include "semm/layers.h"

#include <cmath>
#include <stdexcept>

namespace semm {

using namespace ops;

const Tensor& Params::operator[](const std::string& name) const {
  auto it = m_->find(prefix_ + name);
  if (it == m_->end()) throw std::runtime_error("missing parameter '" + prefix_ + name + "'");
  return it->second;
}

std::vector<float> make_blur_kernel(const std::vector<float>& k1d, float gain) {
  double s = 0;
  for (float a : k1d)
    for (float b : k1d) s += double(a) * b;
  std::vector<float> k;
  for (float a : k1d)
    for (float b : k1d) k.push_back(float(double(a) * b / s * gain));
  return k;
}

namespace layers {
namespace {
const float kInvSqrt2 = float(1.0 / std::sqrt(2.0));
Tensor per_channel(const Tensor& v) { return reshape(v, {v.dim(0), v.dim(1), 1, 1}); }  // (B, C) -> (B, C, 1, 1)
}  // namespace

Tensor equal_linear(const Params& p, const Tensor& x, float lr_mul, bool activate) {
  const Tensor& w = p["weight"];
  float s = lr_mul / std::sqrt(float(w.dim(1)));
  Tensor y = matmul(x, scale(w, s), false, true);
  Tensor b = p.has("bias") ? scale(p["bias"], lr_mul) : Tensor();
  if (activate) return bias_lrelu(y, b);
  return b.defined() ? add(y, reshape(b, {1, b.dim(0)})) : y;
}

Tensor equal_conv2d(const Params& p, const Tensor& x, int stride, int pad) {
  const Tensor& w = p["weight"];
  float s = 1.f / std::sqrt(float(w.dim(1) * w.dim(2) * w.dim(3)));
  return conv2d(x, scale(w, s), p.has("bias") ? p["bias"] : Tensor(), stride, pad);
}

Tensor fused_lrelu(const Params& p, const Tensor& x) { return bias_lrelu(x, p["bias"]); }

Tensor blur(const Tensor& x, const std::vector<float>& k1d, int p0, int p1, float up_factor, bool reflect, int down) {
  int n = int(k1d.size());
  auto k = make_blur_kernel(k1d, up_factor * up_factor);
  if (reflect) return upfirdn2d(pad_reflect(x, p0, p1, p0, p1), k, n, n, 1, down, 0, 0, 0, 0);
  return upfirdn2d(x, k, n, n, 1, down, p0, p1, p0, p1);
}

Tensor conv_layer(const Params& p, const Tensor& x, const ConvLayerCfg& c) {
  Tensor h = x;
  int stride = 1, pad = 0;
  if (c.downsample) {
    int pp = c.pad >= 0 ? c.pad : int(c.blur_kernel.size()) - 2 + (c.k - 1);
    if (c.k == 1) {
      // a 1x1 stride-2 convolution reads every other blurred pixel: blur with down = 2 gives
      // exactly those (a quarter of the work), then the convolution is pointwise
      h = blur(h, c.blur_kernel, (pp + 1) / 2, pp / 2, 1.f, c.reflect, 2);
    } else {
      h = blur(h, c.blur_kernel, (pp + 1) / 2, pp / 2, 1.f, c.reflect);
      stride = 2;
    }
  } else {
    int padding = c.pad >= 0 ? c.pad : c.k / 2;
    if (c.reflect && padding > 0) h = pad_reflect(h, padding, padding, padding, padding);
    else pad = padding;
  }
  Params conv = p.sub("Conv");
  const Tensor& w = conv["weight"];
  float s = 1.f / std::sqrt(float(w.dim(1) * w.dim(2) * w.dim(3)));
  Tensor cb = c.bias && !c.activate && conv.has("bias") ? conv["bias"] : Tensor();
  h = conv2d(h, scale(w, s), cb, stride, pad);
  if (c.activate) h = c.bias ? bias_lrelu(h, p.sub("Act")["bias"]) : bias_lrelu(h, Tensor());
  return h;
}

Tensor resblock(const Params& p, const Tensor& x, const std::vector<float>& blur_kernel, bool reflect) {
  ConvLayerCfg c1;
  c1.reflect = reflect;
  ConvLayerCfg c2 = c1;
  c2.downsample = true, c2.blur_kernel = blur_kernel;
  ConvLayerCfg sk;
  sk.k = 1, sk.downsample = true, sk.blur_kernel = blur_kernel, sk.activate = false, sk.bias = false;  // zero pad
  Tensor res = conv_layer(p.sub("conv2"), conv_layer(p.sub("conv1"), x, c1), c2);
  return lincomb(res, conv_layer(p.sub("skip"), x, sk), kInvSqrt2, kInvSqrt2);
}

Tensor modulated_conv(const Params& p, const Tensor& x, const Tensor& style, bool demodulate, bool upsample) {
  const Tensor& W = p["weight"];  // (out, in, k, k)
  int64_t in = W.dim(1), k = W.dim(2);
  Tensor s = equal_linear(p.sub("modulation"), style);  // (B, in)
  if (demodulate) s = mul(s, rsqrt(add_scalar(mean(square(s), {1}, true), 1e-8f)));
  Tensor xm = mul(x, per_channel(s));
  Tensor w = scale(W, 1.f / std::sqrt(float(in * k * k)));
  if (demodulate) {
    Tensor flat = reshape(w, {w.dim(0), in * k * k});
    Tensor d = rsqrt(add_scalar(sum(square(flat), {1}, true), 1e-8f));  // (out, 1)
    w = reshape(mul(flat, d), W.shape());
  }
  if (upsample) {
    Tensor y = conv_transpose2d(xm, transpose01(w), 2, 0, 0);
    return blur(y, {1, 3, 3, 1}, 1, 1, 2.f);
  }
  return conv2d(xm, w, Tensor(), 1, int(k / 2));
}

Tensor noise_term(const Params& p, const Tensor& noise) { return mul(reshape(p["weight"], {1, 1, 1, 1}), noise); }
Tensor noise_injection(const Params& p, const Tensor& x, const Tensor& noise) { return add(x, noise_term(p, noise)); }

Tensor styled_conv(const Params& p, const Tensor& x, const Tensor& style, const Tensor& noise, bool upsample) {
  Tensor h = modulated_conv(p.sub("conv"), x, style, true, upsample);
  // noise_injection and the activation in one pass over h, the same sums in the same order
  // (paper-config training iteration, serialised profile: binary_planes 739 -> 593 ms, the
  // activation's kernel 353 -> 332)
  return bias_lrelu(h, p.sub("activate")["bias"], 0.2f, 1.4142135623730951f, noise_term(p.sub("noise"), noise));
}

Tensor to_rgb(const Params& p, const Tensor& x, const Tensor& style, const Tensor& skip) {
  Tensor y = add(modulated_conv(p.sub("conv"), x, style, false, false), p["bias"]);
  if (skip.defined()) {
    auto k = make_blur_kernel({1, 3, 3, 1}, 4.f);
    y = add(y, upfirdn2d(skip, k, 4, 4, 2, 1, 2, 1, 2, 1));
  }
  return y;
}

Tensor generator_modulation(const Params& p, const Tensor& x, const Tensor& style) {
  return add(mul(x, per_channel(equal_linear(p.sub("scale"), style))), per_channel(equal_linear(p.sub("bias"), style)));
}

Tensor resolution_preserving_resblock(const Params& p, const Tensor& x, const Tensor& style, const Tensor& n1,
                                      const Tensor& n2) {
  Tensor skip = x;
  if (p.has("skip.Conv.weight")) {
    ConvLayerCfg c;
    c.k = 1, c.activate = false, c.bias = false;
    skip = conv_layer(p.sub("skip"), x, c);
  }
  Tensor res = styled_conv(p.sub("conv2"), styled_conv(p.sub("conv1"), x, style, n1, false), style, n2, false);
  return lincomb(skip, res, kInvSqrt2, kInvSqrt2);
}

Tensor upsampling_resblock(const Params& p, const Tensor& x, const Tensor& style, const Tensor& n1, const Tensor& n2) {
  Tensor skip = x;
  if (p.has("skip.Conv.weight")) {
    ConvLayerCfg c;
    c.k = 1;
    skip = conv_layer(p.sub("skip"), x, c);
  }
  skip = upsample_bilinear2x(skip);
  Tensor res = styled_conv(p.sub("conv2"), styled_conv(p.sub("conv1"), x, style, n1, true), style, n2, false);
  return lincomb(skip, res, kInvSqrt2, kInvSqrt2);
}

Tensor mapping_network(const Params& p, const Tensor& z, const Tensor& cond, int num_layers, float lr_mul) {
  Tensor h = reshape(z, {z.dim(0), z.numel() / z.dim(0)});
  for (int l = 0; l < num_layers; ++l) {
    h = concat({h, cond}, 1);
    h = equal_linear(p.sub("layers." + std::to_string(l)), h, lr_mul, true);
  }
  return reshape(h, z.shape());
}

}  // namespace layers
}  // namespace semm
