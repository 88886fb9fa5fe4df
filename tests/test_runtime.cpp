// Runtime, tape, RNG, Adam and end-to-end training.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "host/ops.h"
#include "host/optim.h"
#include "host/rng.h"
#include "semm/convnet_demo.h"

using namespace semm;

TEST_CASE("devices are listed and the chosen one is reported") {
  auto all = list_devices();
  REQUIRE(!all.empty());
  auto& rt = Runtime::get();
  CHECK(!rt.info().name.empty());
  CHECK(describe(rt.info()).find(rt.info().name) != std::string::npos);
}

TEST_CASE("OpenCL errors name the call and the error; a failed build carries its log") {
  auto& rt = Runtime::get();
  try {
    rt.alloc(size_t(1) << 62);
    FAIL("a 4 EiB buffer was allocated");
  } catch (const ClError& e) {
    std::string m = e.what();
    CHECK(m.find("clCreateBuffer") != std::string::npos);
    CHECK(m.find("CL_") != std::string::npos);
  }
  try {
    rt.compile("broken.cl", "__kernel void f(__global float* x) { x[0] = undefined_name; }");
    FAIL("a broken kernel compiled");
  } catch (const ClError& e) {
    std::string m = e.what();
    CHECK(m.find("clBuildProgram(broken.cl") != std::string::npos);
    CHECK(m.find("CL_BUILD_PROGRAM_FAILURE") != std::string::npos);
    CHECK(m.find("undefined_name") != std::string::npos);  // the compiler's own words
  }
  CHECK_THROWS_WITH_AS(rt.kernel("elementwise", "no_such_kernel"), doctest::Contains("CL_INVALID_KERNEL_NAME"), ClError);
  CHECK(std::string(cl_error_name(CL_OUT_OF_RESOURCES)) == "CL_OUT_OF_RESOURCES");
}

TEST_CASE("the caching allocator reuses freed buffers and tracks the peak") {
  auto& rt = Runtime::get();
  rt.finish();
  auto before = rt.memory();
  { Tensor a = Tensor::empty({1000, 1000}); }
  auto mid = rt.memory();
  { Tensor b = Tensor::empty({1000, 1000}); }
  auto after = rt.memory();
  CHECK(after.allocations == mid.allocations);  // the second tensor took the cached buffer
  CHECK(after.reuses == mid.reuses + 1);
  CHECK(after.peak_in_use >= before.in_use + 4000000);
  CHECK(after.in_use == before.in_use);
}

TEST_CASE("the pool cuts arenas into blocks, merges freed neighbours and keeps blocks apart") {
  auto& rt = Runtime::get();
  BufferPool pool;
  pool.init(rt.context(), 128);
  const size_t MiB = size_t(1) << 20;
  // large requests: one 20 MiB arena serves four 4 MiB blocks
  std::vector<BufferPool::Block*> b;
  for (int i = 0; i < 4; ++i) b.push_back(pool.acquire(4 * MiB));
  CHECK(pool.stats().allocations == 1);
  CHECK(pool.stats().in_use == 16 * MiB);
  // writes to each block land in that block only
  for (int i = 0; i < 4; ++i) {
    std::vector<float> h(MiB, float(i + 1));
    cl_check(clEnqueueWriteBuffer(rt.queue(), BufferPool::mem(b[size_t(i)]), CL_TRUE, 0, 4 * MiB, h.data(), 0, nullptr,
                                  nullptr), "clEnqueueWriteBuffer");
  }
  for (int i = 0; i < 4; ++i) {
    std::vector<float> h(MiB);
    cl_check(clEnqueueReadBuffer(rt.queue(), BufferPool::mem(b[size_t(i)]), CL_TRUE, 0, 4 * MiB, h.data(), 0, nullptr,
                                 nullptr), "clEnqueueReadBuffer");
    CHECK(h.front() == float(i + 1));
    CHECK(h.back() == float(i + 1));
  }
  // two freed neighbours merge: an 8 MiB request fits in their place without a new arena
  pool.release(b[1]), pool.release(b[2]);
  BufferPool::Block* m = pool.acquire(8 * MiB);
  CHECK(pool.stats().allocations == 1);
  CHECK(pool.stats().reuses == 4);  // three from the first arena's tail, one from the merged pair
  // a smaller request cuts a free block (its tail stays free) instead of holding a whole one
  pool.release(m);
  BufferPool::Block* s = pool.acquire(3 * MiB);
  CHECK(BufferPool::size(s) == 3 * MiB);
  CHECK(pool.stats().allocations == 1);
  // odd sizes round up to the alignment; small ones share a 2 MiB arena
  BufferPool::Block* t1 = pool.acquire(17 * 4);
  BufferPool::Block* t2 = pool.acquire(65 * 4);
  CHECK(BufferPool::size(t1) == 512);
  CHECK(pool.stats().allocations == 2);
  pool.release(t1), pool.release(t2), pool.release(s), pool.release(b[0]), pool.release(b[3]);
  CHECK(pool.stats().in_use == 0);
  CHECK(pool.stats().peak_held == 22 * MiB);
  pool.empty_cache();  // every arena is whole again: all go back
  CHECK(pool.stats().cached == 0);
}

TEST_CASE("the pool's footprint stays near the peak in use when sizes vary") {
  // Whole buffers in size classes kept a set of freed buffers per class; here the sizes of
  // one round differ from the last, as layer shapes do between the D and G steps.
  auto& rt = Runtime::get();
  BufferPool pool;
  pool.init(rt.context(), 128);
  size_t peak_live = 0;
  for (int round = 0; round < 6; ++round) {
    std::vector<BufferPool::Block*> live;
    size_t bytes = 0;
    for (int i = 0; i < 12; ++i) {
      const size_t n = (size_t(3 + (round * 7 + i * 5) % 17) << 20) + size_t(round * 4096);
      live.push_back(pool.acquire(n)), bytes += n;
    }
    peak_live = std::max(peak_live, bytes);
    for (auto* x : live) pool.release(x);
  }
  const auto st = pool.stats();
  CHECK(st.in_use == 0);
  CHECK(double(st.peak_held) < 1.35 * double(peak_live));  // without cutting blocks: 1.52, without merging: 1.62
  MESSAGE("peak live " << (peak_live >> 20) << " MiB, peak held " << (st.peak_held >> 20) << " MiB");
}

TEST_CASE("RNG: device draws equal the host mirror bit for bit, and look right") {
  for (bool normal : {true, false}) {
    Rng rng(12345, 7);
    Tensor t = normal ? rng.normal({3, 1, 17, 65}) : rng.uniform({3, 1, 17, 65}, -1.f, 2.f);
    auto host = rng_host(12345, 7, size_t(t.numel()), normal, normal ? 1.f : -1.f, normal ? 0.f : 2.f);
    auto dev = t.to_host();
    size_t same = 0;
    for (size_t i = 0; i < dev.size(); ++i) same += dev[i] == host[i];
    CHECK(same == dev.size());
    CHECK(rng.offset() == 8);
  }
  // every head / block / tail split of the chunks (300007: chunks of 4688 floats, so a chunk can
  // start off a 32-float boundary)
  for (int64_t n : {int64_t(5), int64_t(4099), int64_t(200003), int64_t(300007)}) {
    Rng big(77, 3);
    auto dev = big.normal({n}).to_host();
    CHECK(dev == rng_host(77, 3, size_t(n), true, 1.f, 0.f));
  }
  Rng a(1), b(1), c(2);
  CHECK(a.normal({64}).to_host() == b.normal({64}).to_host());
  CHECK(a.normal({64}).to_host() != c.normal({64}).to_host());
  auto v = Rng(99).normal({200000}).to_host();
  double m = 0, s = 0;
  for (float x : v) m += x;
  m /= double(v.size());
  for (float x : v) s += (x - m) * (x - m);
  s = std::sqrt(s / double(v.size()));
  CHECK(std::fabs(m) < 0.01);
  CHECK(std::fabs(s - 1.0) < 0.01);
  auto u = Rng(5).uniform({100000}).to_host();
  double um = 0;
  size_t outside = 0;
  for (float x : u) {
    outside += !(x >= 0.f && x < 1.f);
    um += x;
  }
  CHECK(outside == 0);
  CHECK(std::fabs(um / double(u.size()) - 0.5) < 0.01);
}

TEST_CASE("Adam matches PyTorch's update (double host reference) over several steps") {
  for (auto [b1, b2] : {std::pair<float, float>{0.f, 0.99f}, {0.9f, 0.999f}}) {
    std::vector<float> p0 = {0.5f, -1.f, 2.f, 0.f, 3.f}, g = {0.1f, -0.2f, 0.3f, 1e-4f, -5.f};
    Tensor p = Tensor::from_host(p0, {5}, true);
    Adam opt;
    opt.add_group({p}, 0.002f, b1, b2, 1e-8f);
    std::vector<double> P(p0.begin(), p0.end()), M(5, 0), V(5, 0);
    for (int step = 1; step <= 4; ++step) {
      std::vector<float> gs;
      for (float x : g) gs.push_back(x * float(step));
      p.set_grad(Tensor::from_host(gs, {5}));
      opt.step();
      for (size_t i = 0; i < 5; ++i) {
        M[i] = b1 * M[i] + (1 - b1) * gs[i];
        V[i] = b2 * V[i] + (1 - b2) * double(gs[i]) * gs[i];
        double bc1 = 1 - std::pow(double(b1), step), bc2 = 1 - std::pow(double(b2), step);
        P[i] -= 0.002 / bc1 * M[i] / (std::sqrt(V[i]) / std::sqrt(bc2) + 1e-8);
      }
    }
    auto got = p.to_host();
    for (size_t i = 0; i < 5; ++i) CHECK(got[i] == doctest::Approx(P[i]).epsilon(1e-6));
  }
}

TEST_CASE("tape: no_grad, detach, accumulation, grad() and NoWeightGradients") {
  Tensor x = Tensor::from_host({1.f, 2.f, 3.f}, {3}, true);
  {
    NoGrad ng;
    CHECK(!ops::mul(x, x).requires_grad());
  }
  Tensor y = ops::mul(x.detach(), x);  // d/dx = detached x
  backward(ops::sum_all(y));
  CHECK(x.grad().to_host() == std::vector<float>{1.f, 2.f, 3.f});
  backward(ops::sum_all(ops::scale(x, 2.f)));  // accumulates
  CHECK(x.grad().to_host() == std::vector<float>{3.f, 4.f, 5.f});
  // grad() leaves .grad alone and differentiates twice: d/dx sum((d/dx x^3)^2) = 36 x^3
  Tensor x3 = ops::mul(ops::square(x), x);
  Tensor g = grad({ops::sum_all(x3)}, {x}, {}, true)[0];
  Tensor gg = grad({ops::sum_all(ops::square(g))}, {x})[0];
  auto v = gg.to_host();
  for (int i = 0; i < 3; ++i) CHECK(v[size_t(i)] == doctest::Approx(36.0 * std::pow(i + 1.0, 3)).epsilon(1e-5));
  CHECK(x.grad().to_host() == std::vector<float>{3.f, 4.f, 5.f});
  // weight gradients can be skipped in an inner pass
  Tensor img = Rng(3).normal({1, 2, 5, 5}).set_requires_grad(true);
  Tensor w = Rng(4).normal({3, 2, 3, 3}).set_requires_grad(true);
  {
    NoWeightGradients nw;
    backward(ops::sum_all(ops::conv2d(img, w, Tensor(), 1, 1)));
  }
  CHECK(img.grad().defined());
  CHECK(!w.grad().defined());
}

// Without create_graph the sweep adds a tensor's gradient terms in place when nothing else refers
// to the partial sum; a term that is someone else's tensor (the caller's grad_out, a gradient a
// rule returned for two inputs, a view of another) must come out unchanged.
TEST_CASE("tape: gradients summed in place leave tensors the sweep does not own intact") {
  Tensor x = Tensor::from_host({1.f, -2.f, 3.f, 0.5f}, {1, 1, 2, 2}, true);
  Tensor go = Tensor::from_host({0.5f, 1.f, -1.f, 2.f}, {1, 1, 2, 2});
  // add's backward hands the same g to both inputs, here one tensor: grad = 2 go, go intact
  backward(ops::add(x, x), go);
  CHECK(x.grad().to_host() == std::vector<float>{1.f, 2.f, -2.f, 4.f});
  CHECK(go.to_host() == std::vector<float>{0.5f, 1.f, -1.f, 2.f});
  x.zero_grad();
  // four uses: the later terms go into the first in place; one use through a view
  Tensor y = ops::add(ops::add(ops::scale(x, 2.f), ops::scale(x, 3.f)),
                      ops::add(ops::mul(x, x), ops::reshape(ops::reshape(x, {4}), {1, 1, 2, 2})));
  Tensor gy = Tensor::from_host({1.f, 1.f, 1.f, 1.f}, {1, 1, 2, 2});
  backward(y, gy);
  CHECK(x.grad().to_host() == std::vector<float>{8.f, 2.f, 12.f, 7.f});  // 2 + 3 + 2x + 1
  CHECK(gy.to_host() == std::vector<float>{1.f, 1.f, 1.f, 1.f});
  x.zero_grad();
  // a requested intermediate's gradient (h) and the caller's grad_out through two uses of x come
  // out as they were
  Tensor h = ops::scale(x, 2.f);
  std::vector<Tensor> gs = grad({ops::sum_all(ops::scale(h, 3.f))}, {h, x});
  CHECK(gs[0].to_host() == std::vector<float>{3.f, 3.f, 3.f, 3.f});
  CHECK(gs[1].to_host() == std::vector<float>{6.f, 6.f, 6.f, 6.f});
  backward(ops::lincomb(ops::bias_lrelu(x, Tensor()), x, 0.5f, 0.5f), go);
  CHECK(go.to_host() == std::vector<float>{0.5f, 1.f, -1.f, 2.f});
}

TEST_CASE("end to end: a conv net trained by Adam lowers its loss, deterministically") {
  auto r1 = train_convnet_demo(30, 7, 2, 17);
  auto r2 = train_convnet_demo(30, 7, 2, 17);
  CHECK(r1.losses.back() < 0.5f * r1.losses.front());
  CHECK(r1.weights == r2.weights);  // bit-identical
  CHECK(r1.losses == r2.losses);
  auto r3 = train_convnet_demo(30, 8, 2, 17);
  CHECK(r3.weights != r1.weights);
}
