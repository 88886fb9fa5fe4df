// matmul / linear on the batched GEMM; backward rules are matmuls again.
#include <stdexcept>

#include "host/gemm.h"
#include "host/ops.h"

namespace semm::ops {

Tensor matmul(const Tensor& a, const Tensor& b, bool ta, bool tb) {
  if (a.rank() != b.rank() || (a.rank() != 2 && a.rank() != 3))
    throw std::invalid_argument("matmul: operands must both be 2-D or 3-D, got " + shape_str(a.shape()) + " and " +
                                shape_str(b.shape()));
  const bool batched = a.rank() == 3;
  const int off = batched ? 1 : 0;
  int64_t B = batched ? a.dim(0) : 1;
  if (batched && b.dim(0) != B) throw std::invalid_argument("matmul: batch sizes differ");
  int64_t ar = a.dim(off), ac = a.dim(off + 1), br = b.dim(off), bc = b.dim(off + 1);
  int64_t M = ta ? ac : ar, K = ta ? ar : ac, Kb = tb ? bc : br, N = tb ? br : bc;
  if (K != Kb)
    throw std::invalid_argument("matmul: inner sizes differ: " + shape_str(a.shape()) + (ta ? "^T" : "") + " x " +
                                shape_str(b.shape()) + (tb ? "^T" : ""));
  Tensor c = Tensor::empty(batched ? Shape{B, M, N} : Shape{M, N});
  GemmDesc g;
  g.ta = ta, g.tb = tb, g.M = int(M), g.N = int(N), g.K = int(K);
  g.lda = int(ac), g.ldb = int(bc), g.ldc = int(N);
  g.batch = int(B), g.strideA = long(ar * ac), g.strideB = long(br * bc), g.strideC = long(M * N);
  if (K == 0) {
    detail::fill_raw(c, 0.f);
  } else {
    gemm(g, a.mem(), b.mem(), c.mem());
  }
  return record(c, "matmul", {a, b}, [a, b, ta, tb](const Tensor& gc, const std::vector<bool>& need) {
    Tensor ga, gb;
    if (need[0]) ga = ta ? matmul(b, gc, tb, true) : matmul(gc, b, false, !tb);
    if (need[1] && weight_gradients_enabled()) gb = tb ? matmul(gc, a, true, ta) : matmul(a, gc, !ta, false);
    return std::vector<Tensor>{ga, gb};
  });
}

Tensor linear(const Tensor& x, const Tensor& w, const Tensor& b) {
  if (x.rank() != 2 || w.rank() != 2 || x.dim(1) != w.dim(1))
    throw std::invalid_argument("linear: x " + shape_str(x.shape()) + " and weight " + shape_str(w.shape()));
  Tensor y = matmul(x, w, false, true);
  if (b.defined()) y = add(y, reshape(b, {1, w.dim(0)}));
  return y;
}

}  // namespace semm::ops
