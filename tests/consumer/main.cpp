// Uses the installed headers and library: one conv on the device, checked on the host.
#include <cmath>
#include <cstdio>

#include "host/ops.h"

int main() {
  using namespace semm;
  Tensor x = Tensor::from_host(std::vector<float>(1 * 1 * 4 * 4, 1.f), {1, 1, 4, 4});
  Tensor w = Tensor::from_host(std::vector<float>(9, 1.f), {1, 1, 3, 3});
  auto y = ops::conv2d(x, w, Tensor(), 1, 1).to_host();
  // a corner sees 4 ones, an edge 6, the centre 9
  bool ok = y[0] == 4.f && y[1] == 6.f && y[5] == 9.f;
  std::printf("consumer: %s (y[0]=%g y[1]=%g y[5]=%g)\n", ok ? "ok" : "WRONG", y[0], y[1], y[5]);
  return ok ? 0 : 1;
}
