// Streaming stores (cl/stream_store.cl) write the same bits as plain stores. Every kernel that
// takes them runs twice on the same inputs, once with the bound at 0 bytes (every output
// streamed) and once with streaming off, on shapes whose planes, rows and chunks start at every
// offset within a line and end in every tail length (1, 3, 17, 31, 65 and longer).
#include <doctest/doctest.h>

#include <cstring>
#include <functional>
#include <limits>
#include <random>

#include "host/conv_raw.h"
#include "host/ops.h"
#include "host/runtime.h"

using namespace semm;

namespace {

Tensor rand_tensor(const Shape& s, std::mt19937& g) {
  size_t n = 1;
  for (auto d : s) n *= size_t(d);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> v(n);
  for (auto& x : v) x = u(g);
  return Tensor::from_host(v, s);
}

// The op's outputs with streaming off and on (the bound restored after)
std::pair<std::vector<float>, std::vector<float>> off_and_on(const std::function<Tensor()>& op) {
  auto& rt = Runtime::get();
  const size_t was = rt.stream_store_min_bytes();
  rt.set_stream_store_min_bytes(std::numeric_limits<size_t>::max());
  std::vector<float> off = op().to_host();
  // the pool hands the freed block out again: NaN in it, so an output the second run leaves
  // unwritten cannot keep the first run's values
  Tensor::full({int64_t(off.size())}, std::numeric_limits<float>::quiet_NaN()).to_host();
  rt.set_stream_store_min_bytes(0);
  std::vector<float> on = op().to_host();
  rt.set_stream_store_min_bytes(was);
  return {off, on};
}

void check_same(const char* what, const std::function<Tensor()>& op) {
  auto [off, on] = off_and_on(op);
  INFO(what);
  REQUIRE(off.size() == on.size());
  CHECK(std::memcmp(off.data(), on.data(), off.size() * sizeof(float)) == 0);
}

}  // namespace

TEST_CASE("streaming stores: elementwise kernels give the same bits") {
  NoGrad ng;
  auto& rt = Runtime::get();
  const size_t was = rt.stream_store_min_bytes();
  rt.set_stream_store_min_bytes(0);
  if (!rt.stream_stores(1)) MESSAGE("this device takes no streaming stores: both runs are plain");
  rt.set_stream_store_min_bytes(was);
  std::mt19937 g(7);
  for (int S : {65, 100, 263, 1024})
    for (int C : {1, 3, 17}) {
      const int N = 3;
      Tensor a = rand_tensor({N, C, 1, S}, g), b = rand_tensor({N, C, 1, S}, g);
      Tensor pc = rand_tensor({N, C, 1, 1}, g), bias = rand_tensor({C}, g);
      Tensor noise = rand_tensor({N, 1, 1, S}, g), noise1 = rand_tensor({1, 1, 1, S}, g);
      INFO("S=" << S << " C=" << C);
      check_same("add", [&] { return ops::add(a, b); });
      check_same("sub", [&] { return ops::sub(a, b); });
      check_same("mul", [&] { return ops::mul(a, b); });
      check_same("div", [&] { return ops::div(a, ops::add_scalar(ops::abs(b), 0.5f)); });
      check_same("lincomb", [&] { return ops::lincomb(a, b, 0.7f, -1.3f); });
      check_same("x * per-plane", [&] { return ops::mul(a, pc); });
      check_same("per-plane * x", [&] { return ops::mul(pc, a); });
      check_same("x + per-plane", [&] { return ops::add(a, pc); });
      check_same("per-plane + x", [&] { return ops::add(pc, a); });
      check_same("lrelu backward", [&] { return ops::lrelu_backward(a, b, 0.2f, 1.4f); });
      check_same("bias_lrelu", [&] { return ops::bias_lrelu(a, bias); });
      check_same("bias_lrelu + noise", [&] { return ops::bias_lrelu(a, bias, 0.2f, 1.4f, noise); });
      check_same("bias_lrelu + shared noise", [&] { return ops::bias_lrelu(a, Tensor(), 0.2f, 1.4f, noise1); });
      check_same("lrelu backward + plane sums", [&] { return ops::lrelu_backward_plane_sums(a, b, 0.2f, 1.4f).first; });
      check_same("plane sums of the lrelu backward",
                 [&] { return ops::lrelu_backward_plane_sums(a, b, 0.2f, 1.4f).second; });
    }
  // (N, C) rows as planes; flat unary chunks of 4100 floats (chunk starts at every line offset)
  Tensor m = rand_tensor({5, 67}, g), m2 = rand_tensor({5, 67}, g);
  check_same("rows add", [&] { return ops::add(m, m2); });
  for (long n : {1L, 17L, 4096L * 3 + 17, 64L * 4099 + 5}) {
    Tensor x = rand_tensor({n}, g);
    INFO("n=" << n);
    check_same("affine", [&] { return ops::affine(x, 1.5f, -0.25f); });
    check_same("square", [&] { return ops::square(x); });
    check_same("clamp", [&] { return ops::clamp(x, -0.5f, 0.25f); });
    check_same("abs", [&] { return ops::abs(x); });
  }
}

TEST_CASE("streaming stores: the F(4x4) convolution and its channels-last copy give the same bits") {
  NoGrad ng;
  std::mt19937 g(11);
  const int was = detail::set_conv_winograd(3);  // F(4x4) wherever it applies
  // W 64 and 32: the input read in place (RAW 1, 2); 16: the phase split; 20: tile rows of 5 (no
  // whole-line stores)
  for (int W : {16, 20, 32, 64})
    for (int C : {5, 17}) {
      const int N = 2, O = 7, H = 8;
      Tensor x = rand_tensor({N, C, H, W}, g), w = rand_tensor({O, C, 3, 3}, g), gy = rand_tensor({N, O, H, W}, g);
      INFO("W=" << W << " C=" << C);
      check_same("forward", [&] { return ops::conv2d(x, w, Tensor(), 1, 1); });
      check_same("weight gradient", [&] { return ops::conv2d_weight_grad(x, gy, w.shape(), 1, 1); });
    }
  detail::set_conv_winograd(was);
}

TEST_CASE("streaming stores: the blur rows give the same bits") {
  NoGrad ng;
  std::mt19937 g(13);
  std::vector<float> k(16);
  const float k1[] = {1, 3, 3, 1};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) k[size_t(i * 4 + j)] = k1[i] * k1[j] / 64.f;
  // rows of 14 .. 131 outputs: the head block stops at the first line start, a shifted last block
  // starts after what the streamed blocks wrote
  for (int W : {17, 31, 33, 65, 129})
    for (int p : {1, 2}) {
      Tensor x = rand_tensor({2, 3, 5, W}, g);
      INFO("W=" << W << " pad=" << p);
      check_same("blur", [&] { return ops::upfirdn2d(x, k, 4, 4, 1, 1, p, p, p, p); });
    }
}
