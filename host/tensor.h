// Tensor: float32, NCHW (rank 1..4), contiguous, in a pooled device buffer, with autograd metadata.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "host/runtime.h"

namespace semm {

using Shape = std::vector<int64_t>;
int64_t numel_of(const Shape& s);
std::string shape_str(const Shape& s);

class Tensor;
struct Node;

struct TensorImpl {
  Shape shape;
  BufferPtr buf;
  bool requires_grad = false;
  std::shared_ptr<Node> grad_fn;          // null for leaves and constants
  std::shared_ptr<TensorImpl> grad;       // accumulated by backward() for leaves
  std::string name;
};

class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(std::shared_ptr<TensorImpl> impl) : impl_(std::move(impl)) {}

  // Uninitialised device tensor.
  static Tensor empty(const Shape& shape);
  static Tensor zeros(const Shape& shape);
  static Tensor full(const Shape& shape, float value);
  static Tensor from_host(const std::vector<float>& data, const Shape& shape, bool requires_grad = false);
  static Tensor from_host(const float* data, const Shape& shape, bool requires_grad = false);

  bool defined() const { return bool(impl_); }
  const Shape& shape() const { return impl_->shape; }
  int64_t dim(int i) const;  // negative i counts from the end
  int rank() const { return int(impl_->shape.size()); }
  int64_t numel() const { return numel_of(impl_->shape); }
  cl_mem mem() const { return impl_->buf->mem(); }

  std::vector<float> to_host() const;      // blocking read
  float item() const;                      // a one-element tensor's value
  void copy_from_host(const float* data);  // same number of elements
  void copy_from(const Tensor& src);       // device copy, same numel

  bool requires_grad() const { return impl_->requires_grad; }
  Tensor& set_requires_grad(bool r = true);
  Tensor grad() const { return impl_->grad ? Tensor(impl_->grad) : Tensor(); }
  void set_grad(const Tensor& g) const { impl_->grad = g.impl_; }  // handle semantics: the tensor is shared
  void zero_grad() const { impl_->grad.reset(); }
  bool is_leaf() const { return !impl_->grad_fn; }
  const std::shared_ptr<Node>& grad_fn() const { return impl_->grad_fn; }

  // Same storage, no history: gradients stop here.
  Tensor detach() const;
  // Same storage with another shape of equal numel (view; shares history via a reshape node).
  Tensor reshape(const Shape& s) const;
  Tensor clone() const;

  const std::string& name() const { return impl_->name; }
  Tensor& set_name(const std::string& n) {
    impl_->name = n;
    return *this;
  }
  TensorImpl* impl() const { return impl_.get(); }
  const std::shared_ptr<TensorImpl>& impl_ptr() const { return impl_; }

 private:
  std::shared_ptr<TensorImpl> impl_;
};

}  // namespace semm
