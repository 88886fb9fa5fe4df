#include "host/optim.h"

#include <cmath>

#include "host/autograd.h"
#include "host/ops.h"

namespace semm {

size_t Adam::add_group(std::vector<Tensor> params, float lr, float beta1, float beta2, float eps) {
  AdamGroup g;
  g.params = std::move(params);
  g.lr = lr, g.beta1 = beta1, g.beta2 = beta2, g.eps = eps;
  groups_.push_back(std::move(g));
  return groups_.size() - 1;
}

void Adam::step() {
  NoGrad ng;
  cl_kernel k = Runtime::get().kernel("optim", "adam");
  for (auto& g : groups_) {
    if (g.m.empty())
      for (auto& p : g.params) {
        g.m.push_back(Tensor::zeros(p.shape()));
        g.v.push_back(Tensor::zeros(p.shape()));
      }
    g.step++;
    // bias corrections in double, rounded once, like PyTorch's Python-float arithmetic
    double bc1 = 1.0 - std::pow(double(g.beta1), double(g.step));
    double bc2 = 1.0 - std::pow(double(g.beta2), double(g.step));
    float step_size = float(double(g.lr) / bc1), sqrt_bc2 = float(std::sqrt(bc2));
    for (size_t i = 0; i < g.params.size(); ++i) {
      Tensor grad = g.params[i].grad();
      if (!grad.defined()) continue;
      long n = long(g.params[i].numel());
      auto [global, local, chunk] = ops::detail::elementwise_launch(n);
      launch(k, {global}, {local}, n, chunk, g.params[i].mem(), grad.mem(), g.m[i].mem(), g.v[i].mem(), g.beta1,
             g.beta2, step_size, sqrt_bc2, g.eps);
    }
  }
}

void Adam::zero_grad() {
  for (auto& g : groups_)
    for (auto& p : g.params) p.zero_grad();
}

}  // namespace semm
