#include "host/tensor.h"

#include <sstream>
#include <stdexcept>

#include "host/autograd.h"
#include "host/ops.h"

namespace semm {

int64_t numel_of(const Shape& s) {
  int64_t n = 1;
  for (auto d : s) n *= d;
  return n;
}

std::string shape_str(const Shape& s) {
  std::ostringstream o;
  o << "(";
  for (size_t i = 0; i < s.size(); ++i) o << (i ? ", " : "") << s[i];
  o << ")";
  return o.str();
}

Tensor Tensor::empty(const Shape& shape) {
  if (shape.empty() || shape.size() > 4) throw std::invalid_argument("tensor rank must be 1..4, got " + shape_str(shape));
  for (auto d : shape)
    if (d < 0) throw std::invalid_argument("negative dimension in " + shape_str(shape));
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape;
  impl->buf = Runtime::get().alloc(size_t(numel_of(shape)) * sizeof(float));
  return Tensor(impl);
}

Tensor Tensor::zeros(const Shape& shape) { return full(shape, 0.f); }

Tensor Tensor::full(const Shape& shape, float value) {
  Tensor t = empty(shape);
  ops::detail::fill_raw(t, value);
  return t;
}

Tensor Tensor::from_host(const std::vector<float>& data, const Shape& shape, bool requires_grad) {
  if (int64_t(data.size()) != numel_of(shape))
    throw std::invalid_argument("from_host: " + std::to_string(data.size()) + " values for shape " + shape_str(shape));
  return from_host(data.data(), shape, requires_grad);
}

Tensor Tensor::from_host(const float* data, const Shape& shape, bool requires_grad) {
  Tensor t = empty(shape);
  t.copy_from_host(data);
  t.impl_->requires_grad = requires_grad;
  return t;
}

int64_t Tensor::dim(int i) const {
  int r = rank();
  if (i < 0) i += r;
  if (i < 0 || i >= r) throw std::out_of_range("dim " + std::to_string(i) + " of shape " + shape_str(shape()));
  return impl_->shape[size_t(i)];
}

void Tensor::copy_from_host(const float* data) {
  size_t bytes = size_t(numel()) * sizeof(float);
  if (!bytes) return;
  cl_check(clEnqueueWriteBuffer(Runtime::get().queue(), mem(), CL_TRUE, 0, bytes, data, 0, nullptr, nullptr),
           "clEnqueueWriteBuffer");
}

std::vector<float> Tensor::to_host() const {
  std::vector<float> v(static_cast<size_t>(numel()));
  if (v.empty()) return v;
  cl_check(clEnqueueReadBuffer(Runtime::get().queue(), mem(), CL_TRUE, 0, v.size() * sizeof(float), v.data(), 0,
                               nullptr, nullptr),
           "clEnqueueReadBuffer");
  return v;
}

float Tensor::item() const {
  if (numel() != 1) throw std::invalid_argument("item() of a tensor with shape " + shape_str(shape()));
  return to_host()[0];
}

void Tensor::copy_from(const Tensor& src) {
  if (src.numel() != numel())
    throw std::invalid_argument("copy_from: " + shape_str(src.shape()) + " into " + shape_str(shape()));
  if (!numel()) return;
  cl_check(clEnqueueCopyBuffer(Runtime::get().queue(), src.mem(), mem(), 0, 0, size_t(numel()) * sizeof(float), 0,
                               nullptr, nullptr),
           "clEnqueueCopyBuffer");
}

Tensor& Tensor::set_requires_grad(bool r) {
  if (r && !is_leaf()) throw std::invalid_argument("requires_grad can only be set on a leaf tensor");
  impl_->requires_grad = r;
  return *this;
}

Tensor Tensor::detach() const {
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = impl_->shape;
  impl->buf = impl_->buf;
  return Tensor(impl);
}

Tensor Tensor::reshape(const Shape& s) const { return ops::reshape(*this, s); }

Tensor Tensor::clone() const {
  Tensor t = empty(shape());
  t.copy_from(*this);
  return t;
}

}  // namespace semm
