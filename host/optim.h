// Adam with per-group lr / betas / eps (PyTorch semantics), state on the device.
#pragma once
#include <string>
#include <vector>

#include "host/tensor.h"

namespace semm {

struct AdamGroup {
  std::vector<Tensor> params;
  float lr = 1e-3f, beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  long step = 0;
  std::vector<Tensor> m, v;  // created on the first step (zeros)
};

class Adam {
 public:
  Adam() = default;
  // Returns the group's index.
  size_t add_group(std::vector<Tensor> params, float lr, float beta1, float beta2, float eps = 1e-8f);
  // One update of every parameter with a gradient (a missing gradient counts as zero, as a
  // PyTorch parameter without .grad is skipped: here it is skipped too).
  void step();
  void zero_grad();
  std::vector<AdamGroup>& groups() { return groups_; }
  const std::vector<AdamGroup>& groups() const { return groups_; }

 private:
  std::vector<AdamGroup> groups_;
};

}  // namespace semm
