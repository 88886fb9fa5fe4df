// Differentiable convolutions. The three ops below are each other's backward rules (as in
// StyleGAN2-ADA's conv2d_gradfix), so second derivatives need no extra kernels.
#include <stdexcept>

#include "host/conv_raw.h"
#include "host/ops.h"

namespace semm::ops {

namespace {
ConvDesc desc_for(const Shape& xs, const Shape& ws, int stride, int pad) {
  return make_conv_desc(int(xs[0]), int(xs[1]), int(xs[2]), int(xs[3]), int(ws[0]), int(ws[2]), int(ws[3]), stride, pad);
}
void check4(const Tensor& t, const char* what) {
  if (t.rank() != 4) throw std::invalid_argument(std::string(what) + " must be 4-D, got " + shape_str(t.shape()));
}
// gx (N, C, H, W) = adjoint of conv2d(., w) applied to gy
Tensor conv2d_input_grad(const Tensor& gy, const Tensor& w, int stride, int pad, int H, int W);
}  // namespace

Tensor conv2d_weight_grad(const Tensor& x, const Tensor& gy, const Shape& wshape, int stride, int pad) {
  ConvDesc d = desc_for(x.shape(), wshape, stride, pad);
  if (gy.shape() != Shape{d.N, d.O, d.OH, d.OW})
    throw std::invalid_argument("conv2d_weight_grad: gy " + shape_str(gy.shape()) + " does not match x " +
                                shape_str(x.shape()) + " and weight " + shape_str(wshape));
  Tensor gw = Tensor::empty(wshape);
  conv2d_backward_weight_raw(d, x.mem(), gy.mem(), gw.mem());
  int H = d.H, W = d.W;
  return record(gw, "conv2d_weight_grad", {x, gy}, [x, gy, stride, pad, H, W](const Tensor& gv, const std::vector<bool>& need) {
    return std::vector<Tensor>{need[0] ? conv2d_input_grad(gy, gv, stride, pad, H, W) : Tensor(),
                               need[1] ? conv2d(x, gv, Tensor(), stride, pad) : Tensor()};
  });
}

namespace {
Tensor conv2d_input_grad(const Tensor& gy, const Tensor& w, int stride, int pad, int H, int W) {
  ConvDesc d = make_conv_desc(int(gy.dim(0)), int(w.dim(1)), H, W, int(w.dim(0)), int(w.dim(2)), int(w.dim(3)), stride, pad);
  if (gy.shape() != Shape{d.N, d.O, d.OH, d.OW})
    throw std::invalid_argument("conv2d_input_grad: gy " + shape_str(gy.shape()) + " does not match weight " +
                                shape_str(w.shape()) + " and output " + std::to_string(H) + "x" + std::to_string(W));
  Tensor gx = Tensor::empty({d.N, d.C, H, W});
  conv2d_backward_data_raw(d, gy.mem(), w.mem(), gx.mem());
  return record(gx, "conv2d_input_grad", {gy, w}, [gy, w, stride, pad](const Tensor& gg, const std::vector<bool>& need) {
    Tensor dgy = need[0] ? conv2d(gg, w, Tensor(), stride, pad) : Tensor();
    Tensor dw = need[1] && weight_gradients_enabled() ? conv2d_weight_grad(gg, gy, w.shape(), stride, pad) : Tensor();
    return std::vector<Tensor>{dgy, dw};
  });
}
}  // namespace

Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor& b, int stride, int pad) {
  check4(x, "conv2d input");
  check4(w, "conv2d weight");
  if (x.dim(1) != w.dim(1))
    throw std::invalid_argument("conv2d: input " + shape_str(x.shape()) + " has " + std::to_string(x.dim(1)) +
                                " channels, weight " + shape_str(w.shape()) + " expects " + std::to_string(w.dim(1)));
  ConvDesc d = desc_for(x.shape(), w.shape(), stride, pad);
  Tensor y = Tensor::empty({d.N, d.O, d.OH, d.OW});
  conv2d_forward_raw(d, x.mem(), w.mem(), y.mem());
  int H = d.H, W = d.W;
  y = record(y, "conv2d", {x, w}, [x, w, stride, pad, H, W](const Tensor& g, const std::vector<bool>& need) {
    Tensor gx = need[0] ? conv2d_input_grad(g, w, stride, pad, H, W) : Tensor();
    Tensor gw = need[1] && weight_gradients_enabled() ? conv2d_weight_grad(x, g, w.shape(), stride, pad) : Tensor();
    return std::vector<Tensor>{gx, gw};
  });
  if (b.defined()) y = add(y, reshape(b, {1, d.O, 1, 1}));
  return y;
}

Tensor conv_transpose2d(const Tensor& x, const Tensor& w, int stride, int pad, int output_padding) {
  check4(x, "conv_transpose2d input");
  check4(w, "conv_transpose2d weight");
  if (x.dim(1) != w.dim(0))
    throw std::invalid_argument("conv_transpose2d: input " + shape_str(x.shape()) + " vs weight " + shape_str(w.shape()));
  if (output_padding >= stride) throw std::invalid_argument("conv_transpose2d: output_padding must be < stride");
  int H = int((x.dim(2) - 1) * stride - 2 * pad + w.dim(2) + output_padding);
  int W = int((x.dim(3) - 1) * stride - 2 * pad + w.dim(3) + output_padding);
  return conv2d_input_grad(x, w, stride, pad, H, W);
}

}  // namespace semm::ops
