// Host-side autograd tape. Each op records a Node whose backward is written with the same
// differentiable ops, so in create_graph mode a gradient can be differentiated again (R1).
#pragma once
#include <functional>
#include <memory>
#include <vector>

#include "host/tensor.h"

namespace semm {

// grads[i] for inputs[i]; need[i] says whether input i leads to a tensor whose gradient is wanted
// (a rule may skip work for the others and return an undefined Tensor).
using BackwardFn = std::function<std::vector<Tensor>(const Tensor& grad_out, const std::vector<bool>& need)>;

struct Node {
  const char* name = "";
  std::vector<Tensor> inputs;
  BackwardFn backward;
};

bool grad_enabled();
// Scope that disables recording (inference, optimizer updates, real-feature targets).
class NoGrad {
 public:
  NoGrad();
  ~NoGrad();
  NoGrad(const NoGrad&) = delete;
  NoGrad& operator=(const NoGrad&) = delete;

 private:
  bool prev_;
};
// Scope that skips weight gradients of conv / linear rules (the inner pass of R1 needs only
// d/dx); the tape also prunes every branch that does not lead to a requested input.
class NoWeightGradients {
 public:
  NoWeightGradients();
  ~NoWeightGradients();

 private:
  bool prev_;
};
bool weight_gradients_enabled();

// Attaches history to `out` when recording is on and some input requires grad.
Tensor record(Tensor out, const char* name, std::vector<Tensor> inputs, BackwardFn fn);

// Accumulates d(loss)/d(leaf) into every leaf's .grad (loss must have one element unless
// grad_out is given). create_graph records the backward itself so it can be differentiated.
void backward(const Tensor& loss, const Tensor& grad_out = Tensor(), bool create_graph = false);

// Returns d(sum_i <outputs[i], grad_outputs[i]>)/d(inputs[j]) without touching .grad;
// an input the outputs do not depend on gets zeros.
std::vector<Tensor> grad(const std::vector<Tensor>& outputs, const std::vector<Tensor>& inputs,
                         const std::vector<Tensor>& grad_outputs = {}, bool create_graph = false);

}  // namespace semm
