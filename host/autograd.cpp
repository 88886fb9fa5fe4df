#include "host/autograd.h"

#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "host/ops.h"

namespace semm {

static thread_local bool g_grad_enabled = true;
static thread_local bool g_weight_grads = true;

bool grad_enabled() { return g_grad_enabled; }
NoGrad::NoGrad() : prev_(g_grad_enabled) { g_grad_enabled = false; }
NoGrad::~NoGrad() { g_grad_enabled = prev_; }
NoWeightGradients::NoWeightGradients() : prev_(g_weight_grads) { g_weight_grads = false; }
NoWeightGradients::~NoWeightGradients() { g_weight_grads = prev_; }
bool weight_gradients_enabled() { return g_weight_grads; }

Tensor record(Tensor out, const char* name, std::vector<Tensor> inputs, BackwardFn fn) {
  if (!g_grad_enabled) return out;
  bool any = false;
  for (auto& t : inputs) any = any || (t.defined() && t.requires_grad());
  if (!any) return out;
  auto node = std::make_shared<Node>();
  node->name = name;
  node->inputs = std::move(inputs);
  node->backward = std::move(fn);
  out.impl()->requires_grad = true;
  out.impl()->grad_fn = node;
  return out;
}

namespace {
// Reverse-mode sweep shared by backward() and grad().
struct Sweep {
  std::vector<TensorImpl*> order;  // topological: inputs before outputs
  std::unordered_map<TensorImpl*, Tensor> keep;  // owning handles so raw pointers stay valid
  std::unordered_set<TensorImpl*> seen;

  void visit(const Tensor& root) {
    // iterative DFS post-order (deep generators would overflow a recursive one)
    std::vector<std::pair<Tensor, size_t>> stack{{root, 0}};
    if (!seen.insert(root.impl()).second) return;
    while (!stack.empty()) {
      auto& [t, i] = stack.back();
      auto& fn = t.grad_fn();
      if (fn && i < fn->inputs.size()) {
        const Tensor& in = fn->inputs[i++];
        if (in.defined() && in.requires_grad() && seen.insert(in.impl()).second) stack.push_back({in, 0});
        continue;
      }
      keep[t.impl()] = t;
      order.push_back(t.impl());
      stack.pop_back();
    }
  }
};

// The sum of two gradients of one tensor. Without create_graph, a partial sum that nothing else
// refers to (its handle is the sweep's map entry, its buffer that handle's alone) takes the next
// term in place: no new buffer, and the sum's pass writes lines it has just read instead of
// fresh ones (paper-config training iteration, 4 alternations: 6.07-6.58 s against 6.36-8.29,
// the pool's peak 3498 against 3790 MiB).
Tensor accumulate(const Tensor& a, const Tensor& b, bool create_graph) {
  if (!a.defined()) return b;
  if (!create_graph && a.impl_ptr().use_count() == 1 && a.impl()->buf.use_count() == 1 && !a.grad_fn() &&
      a.shape() == b.shape()) {
    ops::detail::add_into(a, b);
    return a;
  }
  return ops::add(a, b);
}

// Runs the sweep; targets are the tensors whose gradients are wanted. Returns their grads.
std::unordered_map<TensorImpl*, Tensor> run(const std::vector<Tensor>& outputs, const std::vector<Tensor>& grad_outs,
                                            const std::unordered_set<TensorImpl*>& targets, bool all_leaves,
                                            bool create_graph) {
  Sweep s;
  for (auto& o : outputs) s.visit(o);
  // needed[t]: t is a target or some input of t's node is needed
  std::unordered_set<TensorImpl*> needed;
  for (TensorImpl* t : s.order) {
    bool need = targets.count(t) || (all_leaves && !t->grad_fn && t->requires_grad);
    if (!need && t->grad_fn)
      for (auto& in : t->grad_fn->inputs)
        if (in.defined() && needed.count(in.impl())) need = true;
    if (need) needed.insert(t);
  }
  std::unordered_map<TensorImpl*, Tensor> grads;
  for (size_t i = 0; i < outputs.size(); ++i)
    grads[outputs[i].impl()] = accumulate(grads[outputs[i].impl()], grad_outs[i], create_graph);

  std::unique_ptr<NoGrad> guard;
  if (!create_graph) guard = std::make_unique<NoGrad>();
  std::unordered_map<TensorImpl*, Tensor> result;
  for (auto it = s.order.rbegin(); it != s.order.rend(); ++it) {
    TensorImpl* t = *it;
    auto g = grads.find(t);
    if (g == grads.end() || !needed.count(t)) continue;
    Tensor gt = g->second;
    grads.erase(g);
    bool is_target = targets.count(t) || (all_leaves && !t->grad_fn && t->requires_grad);
    if (is_target) result[t] = gt;
    if (!t->grad_fn) continue;
    Node& node = *t->grad_fn;
    std::vector<bool> need(node.inputs.size(), false);
    bool any = false;
    for (size_t i = 0; i < node.inputs.size(); ++i) {
      need[i] = node.inputs[i].defined() && node.inputs[i].requires_grad() && needed.count(node.inputs[i].impl());
      any = any || need[i];
    }
    if (!any) continue;
    std::vector<Tensor> gin = node.backward(gt, need);
    if (gin.size() != node.inputs.size())
      throw std::logic_error(std::string("backward of ") + node.name + " returned the wrong number of gradients");
    for (size_t i = 0; i < gin.size(); ++i) {
      if (!need[i] || !gin[i].defined()) continue;
      const Tensor& in = node.inputs[i];
      if (gin[i].shape() != in.shape())
        throw std::logic_error(std::string("backward of ") + node.name + ": gradient shape " +
                               shape_str(gin[i].shape()) + " != input shape " + shape_str(in.shape()));
      grads[in.impl()] = accumulate(grads[in.impl()], gin[i], create_graph);
    }
  }
  return result;
}
}  // namespace

void backward(const Tensor& loss, const Tensor& grad_out, bool create_graph) {
  if (!loss.requires_grad()) throw std::invalid_argument("backward: the loss does not require grad");
  Tensor g = grad_out;
  if (!g.defined()) {
    if (loss.numel() != 1) throw std::invalid_argument("backward: grad_out needed for a non-scalar " + shape_str(loss.shape()));
    g = Tensor::full(loss.shape(), 1.f);
  }
  auto res = run({loss}, {g}, {}, true, create_graph);
  for (auto& [impl, gr] : res) {
    if (impl->grad_fn) continue;  // only leaves keep .grad
    Tensor add = create_graph ? gr : gr.detach();
    if (impl->grad) {
      std::unique_ptr<NoGrad> ng;
      if (!create_graph) ng = std::make_unique<NoGrad>();
      impl->grad = ops::add(Tensor(impl->grad), add).impl_ptr();
    } else {
      impl->grad = add.impl_ptr();
    }
  }
}

std::vector<Tensor> grad(const std::vector<Tensor>& outputs, const std::vector<Tensor>& inputs,
                         const std::vector<Tensor>& grad_outputs, bool create_graph) {
  std::vector<Tensor> gos = grad_outputs;
  if (gos.empty())
    for (auto& o : outputs) {
      if (o.numel() != 1) throw std::invalid_argument("grad: grad_outputs needed for non-scalar outputs");
      gos.push_back(Tensor::full(o.shape(), 1.f));
    }
  std::unordered_set<TensorImpl*> targets;
  for (auto& i : inputs) targets.insert(i.impl());
  std::vector<Tensor> live;
  for (auto& o : outputs)
    if (o.requires_grad()) live.push_back(o);
  std::vector<Tensor> live_g;
  for (size_t i = 0; i < outputs.size(); ++i)
    if (outputs[i].requires_grad()) live_g.push_back(gos[i]);
  auto res = run(live, live_g, targets, false, create_graph);
  std::vector<Tensor> out;
  for (auto& i : inputs) {
    auto it = res.find(i.impl());
    out.push_back(it != res.end() ? it->second : Tensor::zeros(i.shape()));
  }
  return out;
}

}  // namespace semm
