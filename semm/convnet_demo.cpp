#include "semm/convnet_demo.h"

#include <cstdio>

#include "host/ops.h"
#include "host/optim.h"
#include "host/rng.h"

namespace semm {

using namespace ops;

namespace {
struct Net {
  Tensor w1, b1, w2, b2, w3, b3;
  std::vector<Tensor> params() const { return {w1, b1, w2, b2, w3, b3}; }
};
Net make_net(Rng& rng, float s) {
  auto p = [&](const Shape& sh, float std) { return rng.normal(sh, 0.f, std).set_requires_grad(true); };
  return {p({8, 2, 3, 3}, s), p({8}, 0.1f), p({8, 8, 3, 3}, s * 0.5f), p({8}, 0.1f), p({1, 8, 1, 1}, s), p({1}, 0.1f)};
}
Tensor forward(const Net& n, const Tensor& x) {
  Tensor h = bias_lrelu(conv2d(x, n.w1, Tensor(), 1, 1), n.b1);
  h = bias_lrelu(conv2d(h, n.w2, Tensor(), 2, 1), n.b2);
  return conv2d(upsample_bilinear2x(h), n.w3, n.b3, 1, 0);
}
}  // namespace

ConvnetDemoResult train_convnet_demo(int steps, uint64_t seed, int batch, int size, bool verbose) {
  Rng rng(seed);
  Net teacher = make_net(rng, 0.6f), student = make_net(rng, 0.3f);
  Adam opt;
  opt.add_group(student.params(), 1e-2f, 0.9f, 0.999f);
  ConvnetDemoResult r;
  for (int step = 0; step < steps; ++step) {
    Tensor x = rng.normal({batch, 2, size, size});
    Tensor target;
    {
      NoGrad ng;
      target = forward(teacher, x);
    }
    Tensor loss = mean_all(square(sub(forward(student, x), target)));
    opt.zero_grad();
    backward(loss);
    opt.step();
    r.losses.push_back(loss.item());  // the only read-back per step
    if (verbose && (step % 10 == 0 || step + 1 == steps)) std::printf("step %4d  loss %.6f\n", step, r.losses.back());
  }
  for (auto& p : student.params()) {
    auto v = p.to_host();
    r.weights.insert(r.weights.end(), v.begin(), v.end());
  }
  return r;
}

}  // namespace semm
