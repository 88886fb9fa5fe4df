// Every op against its double-precision reference: forward, gradients (central finite
// differences) and, for the ops R1 differentiates twice, second derivatives. The table runs with
// the CPU-shaped and the GPU-shaped kernels, both on the test device (PoCL in CI).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "op_check.h"

using namespace semm;
using semm::test::Gen;
using semm::test::OpCase;
namespace R = semm::ref;

namespace {
R::T ew(const R::T& a, const std::function<double(double)>& f) { return R::unary(a, f); }
const double kSqrt2 = std::sqrt(2.0);
const float kSqrt2f = 1.4142135623730951f;

std::vector<float> blur_kernel(std::vector<float> k1, float gain) {
  std::vector<float> k;
  double s = 0;
  for (float a : k1)
    for (float b : k1) s += double(a) * b;
  for (float a : k1)
    for (float b : k1) k.push_back(float(double(a) * b / s * gain));
  return k;
}

std::vector<OpCase> table() {
  std::vector<OpCase> t;
  using V = std::vector<Tensor>;
  using RV = std::vector<R::T>;
  // elementwise with broadcasting over N, C and S
  t.push_back({"add_bcast_c", {{2, 3, 5, 7}, {1, 3, 1, 1}}, [](const V& x) { return ops::add(x[0], x[1]); },
               [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return a + b; }); }});
  OpCase lc{"lincomb_bcast_c", {{2, 3, 17, 5}, {1, 3, 1, 1}}, [](const V& x) { return ops::lincomb(x[0], x[1], 0.7f, -1.3f); },
            [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return 0.7 * a - 1.3 * b; }); }};
  t.push_back(lc);
  t.push_back({"lincomb_equal", {{2, 3, 31}, {2, 3, 31}}, [](const V& x) { return ops::lincomb(x[0], x[1], 0.5f, 0.5f); },
               [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return 0.5 * (a + b); }); }});
  t.push_back({"sub_bcast_n", {{3, 17}, {1, 17}}, [](const V& x) { return ops::sub(x[0], x[1]); },
               [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return a - b; }); }});
  OpCase mul{"mul_bcast_s", {{2, 3, 4, 4}, {2, 3, 1, 1}}, [](const V& x) { return ops::mul(x[0], x[1]); },
             [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return a * b; }); }};
  mul.second_order = true, mul.so_x = 0, mul.so_w = 1;
  t.push_back(mul);
  // planes of >= 64 (81 = 5 vectors + 1): the per-plane factor's gradient from one pass
  // (plane_dots), also under create_graph; the factor first, and one shared over the batch
  OpCase mp{"mul_bcast_planes", {{2, 3, 9, 9}, {2, 3, 1, 1}}, [](const V& x) { return ops::mul(x[0], x[1]); },
            [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return a * b; }); }};
  mp.second_order = true, mp.so_x = 0, mp.so_w = 1;
  t.push_back(mp);
  t.push_back({"mul_planes_factor_first", {{1, 2, 1, 1}, {3, 2, 17, 5}}, [](const V& x) { return ops::mul(x[0], x[1]); },
               [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return a * b; }); }});
  t.push_back({"div", {{1, 65}, {1, 65}}, [](const V& x) { return ops::div(x[0], x[1]); },
               [](const RV& x) { return R::binary(x[0], x[1], [](double a, double b) { return a / b; }); },
               {Gen::Normal, Gen::Positive}});
  t.push_back({"affine", {{31}}, [](const V& x) { return ops::affine(x[0], -1.5f, 0.25f); },
               [](const RV& x) { return ew(x[0], [](double a) { return -1.5 * a + 0.25; }); }});
  t.push_back({"clamp", {{3, 17}}, [](const V& x) { return ops::clamp(x[0], -0.1f, 0.f); },
               [](const RV& x) { return ew(x[0], [](double a) { return std::min(std::max(a, -0.1), 0.0); }); },
               {Gen::AwayFromZero}});
  OpCase sq{"sqrt", {{2, 17}}, [](const V& x) { return ops::sqrt(x[0]); },
            [](const RV& x) { return ew(x[0], [](double a) { return std::sqrt(a); }); }, {Gen::Positive}};
  sq.second_order = true;
  t.push_back(sq);
  OpCase rs{"rsqrt", {{3, 5}}, [](const V& x) { return ops::rsqrt(x[0]); },
            [](const RV& x) { return ew(x[0], [](double a) { return 1 / std::sqrt(a); }); }, {Gen::Positive}};
  rs.second_order = true;
  t.push_back(rs);
  OpCase sqr{"square", {{1, 3, 3, 3}}, [](const V& x) { return ops::square(x[0]); },
             [](const RV& x) { return ew(x[0], [](double a) { return a * a; }); }};
  sqr.second_order = true;
  t.push_back(sqr);
  t.push_back({"abs", {{65}}, [](const V& x) { return ops::abs(x[0]); },
               [](const RV& x) { return ew(x[0], [](double a) { return std::fabs(a); }); }, {Gen::AwayFromZero}});
  OpCase sp{"softplus", {{4, 17}}, [](const V& x) { return ops::softplus(x[0]); },
            [](const RV& x) { return ew(x[0], [](double a) { return std::log1p(std::exp(a)); }); }};
  sp.second_order = true;
  t.push_back(sp);
  t.push_back({"sigmoid", {{17}}, [](const V& x) { return ops::sigmoid(x[0]); },
               [](const RV& x) { return ew(x[0], [](double a) { return 1 / (1 + std::exp(-a)); }); }});
  t.push_back({"exp_log", {{3, 3}}, [](const V& x) { return ops::log(ops::exp(x[0])); },
               [](const RV& x) { return x[0]; }});
  // reductions
  OpCase st{"sum_to_c", {{3, 17, 3, 5}}, [](const V& x) { return ops::sum_to(x[0], {1, 17, 1, 1}); },
            [](const RV& x) { return R::sum_to(x[0], {1, 17, 1, 1}); }};
  st.second_order = true;
  t.push_back(st);
  t.push_back({"sum_to_ns", {{2, 3, 31, 1}}, [](const V& x) { return ops::sum_to(x[0], {1, 3, 1, 1}); },
               [](const RV& x) { return R::sum_to(x[0], {1, 3, 1, 1}); }});
  t.push_back({"mean_hw_large", {{2, 3, 65, 65}}, [](const V& x) { return ops::mean(x[0], {2, 3}, true); },
               [](const RV& x) {
                 R::T s = R::sum_to(x[0], {2, 3, 1, 1});
                 for (auto& v : s.v) v /= 65.0 * 65.0;
                 return s;
               }});
  t.push_back({"sum_all", {{1, 3, 17, 31}}, [](const V& x) { return ops::sum_all(x[0]); },
               [](const RV& x) { return R::T{{1}, {R::sum_to(x[0], {1, 1, 1, 1}).v[0]}}; }});
  // activations and normalisation
  OpCase bl{"bias_lrelu", {{2, 3, 5, 5}, {3}},
            [](const V& x) { return ops::bias_lrelu(x[0], x[1]); },
            [](const RV& x) { return R::bias_lrelu(x[0], &x[1], 0.2, kSqrt2); }, {Gen::AwayFromZero, Gen::Normal}};
  bl.gen = {Gen::AwayFromZero, Gen::Normal};
  t.push_back(bl);
  // ... with StyleGAN2's noise (N, 1, H, W) added first, shared by the channels: planes of >= 64
  // (the plane kernel; squared, so the incoming gradient depends on the noise), short planes (the
  // element kernel), one noise map for the whole batch
  auto noisy = [](const RV& x, double bscale, bool sq) {
    R::T b = x[1];
    for (auto& v : b.v) v *= bscale;
    R::T y = R::bias_lrelu(R::binary(x[0], x[2], [](double a, double c) { return a + c; }), &b, 0.2, kSqrt2);
    if (sq)
      for (auto& v : y.v) v *= v;
    return y;
  };
  OpCase bn{"bias_noise_lrelu_planes_sq", {{2, 3, 9, 9}, {3}, {2, 1, 9, 9}},
            [](const V& x) {
              Tensor y = ops::bias_lrelu(x[0], ops::scale(x[1], 0.1f), 0.2f, kSqrt2f, ops::scale(x[2], 0.1f));
              return ops::mul(y, y);
            },
            [noisy](const RV& x) {
              RV s = x;
              for (auto& v : s[2].v) v *= 0.1;
              return noisy(s, 0.1, true);
            }};
  bn.gen = {Gen::AwayFromZero, Gen::Normal, Gen::Normal};
  bn.second_order = true, bn.so_x = 0, bn.so_w = 2;
  t.push_back(bn);
  OpCase bs{"bias_noise_lrelu_short", {{2, 3, 3, 5}, {3}, {2, 1, 3, 5}},
            [](const V& x) { return ops::bias_lrelu(x[0], ops::scale(x[1], 0.1f), 0.2f, kSqrt2f, ops::scale(x[2], 0.1f)); },
            [noisy](const RV& x) {
              RV s = x;
              for (auto& v : s[2].v) v *= 0.1;
              return noisy(s, 0.1, false);
            }};
  bs.gen = {Gen::AwayFromZero, Gen::Normal, Gen::Normal};
  t.push_back(bs);
  OpCase bsh = bs;
  bsh.name = "bias_noise_lrelu_shared", bsh.inputs = {{3, 2, 9, 9}, {2}, {1, 1, 9, 9}};
  t.push_back(bsh);
  // planes of >= 64 (81 = 5 vectors + 1): the CPU backward's mask multiply fused with the bias
  // gradient's per-plane sums (lrelu_backward_plane_sums), also under create_graph. Squared, so
  // the incoming gradient depends on the bias; the bias scaled by 0.1 keeps x + b off the kink.
  OpCase blp{"bias_lrelu_planes_sq", {{2, 3, 9, 9}, {3}},
             [](const V& x) {
               Tensor y = ops::bias_lrelu(x[0], ops::scale(x[1], 0.1f));
               return ops::mul(y, y);
             },
             [](const RV& x) {
               R::T b = x[1];
               for (auto& v : b.v) v *= 0.1;
               R::T y = R::bias_lrelu(x[0], &b, 0.2, kSqrt2);
               for (auto& v : y.v) v *= v;
               return y;
             },
             {Gen::AwayFromZero, Gen::Normal}};
  blp.second_order = true, blp.so_x = 0, blp.so_w = 1;
  t.push_back(blp);
  OpCase bl2{"bias_lrelu_2d_nobias", {{3, 17}},
             [](const V& x) { return ops::bias_lrelu(x[0], Tensor()); },
             [](const RV& x) { return R::bias_lrelu(x[0], nullptr, 0.2, kSqrt2); }, {Gen::AwayFromZero}};
  bl2.second_order = true;
  t.push_back(bl2);
  OpCase nc{"normalize_channels", {{2, 8, 3, 3}}, [](const V& x) { return ops::normalize_channels(x[0]); },
            [](const RV& x) { return R::normalize_channels(x[0], 1e-8); }};
  nc.second_order = true;
  t.push_back(nc);
  t.push_back({"l1_loss", {{2, 1, 5, 7}, {2, 1, 5, 7}}, [](const V& x) { return ops::l1_loss(x[0], x[1]); },
               [](const RV& x) {
                 double s = 0;
                 for (size_t i = 0; i < x[0].v.size(); ++i) s += std::fabs(x[0].v[i] - x[1].v[i]);
                 return R::T{{1}, {s / double(x[0].v.size())}};
               }});
  // dense
  for (int ta = 0; ta < 2; ++ta)
    for (int tb = 0; tb < 2; ++tb) {
      Shape sa = ta ? Shape{17, 3} : Shape{3, 17}, sb = tb ? Shape{31, 17} : Shape{17, 31};
      OpCase mm{"matmul_t" + std::to_string(ta) + std::to_string(tb), {sa, sb},
                [ta, tb](const V& x) { return ops::matmul(x[0], x[1], ta, tb); },
                [ta, tb](const RV& x) { return R::matmul(x[0], x[1], ta, tb); }};
      mm.second_order = ta == tb, mm.so_x = 0, mm.so_w = 1;
      t.push_back(mm);
    }
  t.push_back({"matmul_batched", {{2, 5, 65}, {2, 65, 3}}, [](const V& x) { return ops::matmul(x[0], x[1]); },
               [](const RV& x) { return R::matmul(x[0], x[1], false, false); }});
  OpCase lin{"linear", {{3, 17}, {5, 17}, {5}}, [](const V& x) { return ops::linear(x[0], x[1], x[2]); },
             [](const RV& x) {
               R::T y = R::matmul(x[0], x[1], false, true);
               return R::binary(y, R::T{{1, 5}, x[2].v}, [](double a, double b) { return a + b; });
             }};
  lin.second_order = true, lin.so_x = 0, lin.so_w = 1;
  t.push_back(lin);
  // convolutions
  struct CS {
    int n, c, h, w, o, k, s, p;
  };
  for (CS q : {CS{2, 3, 7, 6, 5, 3, 1, 1}, CS{1, 1, 17, 17, 3, 3, 2, 0}, CS{2, 4, 9, 9, 3, 5, 1, 2},
               CS{3, 3, 5, 5, 2, 1, 1, 0}, CS{1, 2, 8, 8, 3, 3, 2, 1}, CS{2, 1, 4, 4, 1, 1, 2, 0},
               CS{2, 2, 5, 3, 9, 1, 1, 0}}) {  // (1x1 from few channels, as the 2-channel input layer)
    std::string nm = "conv2d_c" + std::to_string(q.c) + "_k" + std::to_string(q.k) + "_s" + std::to_string(q.s) + "_p" +
                     std::to_string(q.p) + "_" + std::to_string(q.h) + "x" + std::to_string(q.w);
    OpCase cv{nm, {{q.n, q.c, q.h, q.w}, {q.o, q.c, q.k, q.k}},
              [q](const V& x) { return ops::conv2d(x[0], x[1], Tensor(), q.s, q.p); },
              [q](const RV& x) { return R::conv2d(x[0], x[1], q.s, q.p); }};
    cv.second_order = q.k <= 3 && q.n * q.c * q.h * q.w <= 300, cv.so_x = 0, cv.so_w = 1;
    t.push_back(cv);
  }
  OpCase cvb{"conv2d_bias", {{2, 3, 5, 5}, {4, 3, 3, 3}, {4}},
             [](const V& x) { return ops::conv2d(x[0], x[1], x[2], 1, 1); },
             [](const RV& x) {
               return R::binary(R::conv2d(x[0], x[1], 1, 1), R::T{{1, 4, 1, 1}, x[2].v},
                                [](double a, double b) { return a + b; });
             }};
  t.push_back(cvb);
  struct TS {
    int n, c, h, o, k, s, p, op;
  };
  // the last two are wide enough (outputs 99 and 100 columns) for col2im's 32-column vector blocks
  for (TS q : {TS{2, 3, 5, 4, 3, 2, 0, 0}, TS{1, 2, 4, 3, 4, 2, 1, 0}, TS{2, 3, 3, 2, 3, 2, 1, 1},
               TS{1, 1, 49, 2, 3, 2, 0, 0}, TS{1, 1, 50, 2, 4, 2, 1, 0}}) {
    std::string nm = "conv_transpose2d_k" + std::to_string(q.k) + "_s" + std::to_string(q.s) + "_p" +
                     std::to_string(q.p) + "_op" + std::to_string(q.op);
    OpCase ct{nm, {{q.n, q.c, q.h, q.h}, {q.c, q.o, q.k, q.k}},
              [q](const V& x) { return ops::conv_transpose2d(x[0], x[1], q.s, q.p, q.op); },
              [q](const RV& x) { return R::conv_transpose2d(x[0], x[1], q.s, q.p, q.op); }};
    ct.second_order = q.h <= 5, ct.so_x = 0, ct.so_w = 1;
    t.push_back(ct);
  }
  OpCase wg{"conv2d_weight_grad", {{2, 3, 6, 5}, {2, 4, 3, 3}},
            [](const V& x) { return ops::conv2d_weight_grad(x[0], x[1], {4, 3, 3, 3}, 2, 1); },
            [](const RV& x) { return R::conv2d_weight_grad(x[0], x[1], {4, 3, 3, 3}, 2, 1); }};
  wg.second_order = true, wg.so_x = 0, wg.so_w = 1;
  t.push_back(wg);
  // resampling and layout
  OpCase pr{"pad_reflect", {{2, 3, 5, 6}}, [](const V& x) { return ops::pad_reflect(x[0], 2, 1, 2, 1); },
            [](const RV& x) { return R::pad_reflect(x[0], 2, 1, 2, 1); }};
  pr.second_order = true;
  t.push_back(pr);
  struct US {
    std::vector<float> k1;
    float gain;
    int up, down, p0, p1, h, w = 0;  // w = 0: h + 1 columns
  };
  for (US q : {US{{1, 3, 3, 1}, 1, 1, 1, 2, 1, 5}, US{{1, 2, 1}, 1, 2, 2, 1, 2, 7}, US{{1, 3, 3, 1}, 4, 2, 1, 2, 1, 3},
               US{{1, 3, 3, 1}, 1, 1, 2, 2, 2, 17}, US{{1, 3, 3, 1}, 1, 1, 1, -1, 1, 6},
               US{{1, 3, 3, 1}, 1, 1, 2, 1, 1, 17}, US{{1, 3, 3, 1}, 4, 2, 1, 2, 2, 31},  // blur + down 2; its adjoint
               // wide enough for the CPU rows kernel's vector blocks between its point-wise row ends
               US{{1, 3, 3, 1}, 1, 1, 1, 2, 2, 65}, US{{1, 3, 3, 1}, 1, 1, 2, 1, 1, 65}, US{{1, 2, 1}, 1, 1, 2, 1, 1, 65},
               // rank-1 filters at up = 1 (down 1 or 2) run separably there: rows wide enough for its
               // four-block and one-block loops and both row ends
               US{{1, 3, 3, 1}, 4, 1, 1, 1, 1, 3, 161}, US{{1, 3, 3, 1}, 1, 1, 1, 2, 2, 5, 97},
               US{{1, 2, 1}, 1, 1, 1, 1, 1, 3, 83}, US{{1, 4, 6, 4, 1}, 1, 1, 1, 2, 2, 3, 150},
               US{{1, 3, 3, 1}, 1, 1, 2, 1, 1, 3, 161}, US{{1, 3, 3, 1}, 1, 1, 2, 2, 2, 4, 130},  // ... down 2
               US{{1, 4, 6, 4, 1}, 1, 1, 2, 2, 2, 3, 99},
               // up 2 on the private-row kernel: an odd row width, an odd left pad
               US{{1, 3, 3, 1}, 4, 2, 1, 2, 1, 3, 65}, US{{1, 3, 3, 1}, 4, 2, 1, 1, 2, 3, 40}}) {
    auto k = blur_kernel(q.k1, q.gain);
    int kk = int(q.k1.size());
    std::string nm = "upfirdn2d_k" + std::to_string(kk) + "_up" + std::to_string(q.up) + "_down" +
                     std::to_string(q.down) + "_pad" + std::to_string(q.p0) + std::to_string(q.p1);
    if (q.w) nm += "_w" + std::to_string(q.w);
    OpCase uf{nm, {{2, 3, q.h, q.w ? q.w : q.h + 1}},
              [q, k, kk](const V& x) { return ops::upfirdn2d(x[0], k, kk, kk, q.up, q.down, q.p0, q.p1, q.p0, q.p1); },
              [q, k, kk](const RV& x) { return R::upfirdn2d(x[0], k, kk, kk, q.up, q.down, q.p0, q.p1, q.p0, q.p1); }};
    uf.second_order = q.h <= 7;
    t.push_back(uf);
  }
  {  // a filter that is not rank 1 on the same wide rows: every tap of the 2-D filter
    const std::vector<float> k = {0.1f, -0.3f, 0.2f, 0.5f, 0.05f, 0.4f, -0.2f, 0.3f, 0.15f};
    t.push_back({"upfirdn2d_k3_not_separable_w150", {{2, 2, 4, 150}},
                 [k](const V& x) { return ops::upfirdn2d(x[0], k, 3, 3, 1, 1, 1, 1, 1, 1); },
                 [k](const RV& x) { return R::upfirdn2d(x[0], k, 3, 3, 1, 1, 1, 1, 1, 1); }});
  }
  OpCase bi{"bilinear2x", {{2, 3, 5, 3}}, [](const V& x) { return ops::upsample_bilinear2x(x[0]); },
            [](const RV& x) { return R::bilinear2x(x[0]); }};
  bi.second_order = true;
  t.push_back(bi);
  OpCase biw{"bilinear2x_wide", {{2, 2, 5, 31}}, [](const V& x) { return ops::upsample_bilinear2x(x[0]); },
             [](const RV& x) { return R::bilinear2x(x[0]); }};  // the CPU rows kernels' vector blocks
  biw.second_order = true;
  t.push_back(biw);
  OpCase biw2{"bilinear2x_wide65", {{1, 2, 3, 65}}, [](const V& x) { return ops::upsample_bilinear2x(x[0]); },
              [](const RV& x) { return R::bilinear2x(x[0]); }};  // several 16-column adjoint blocks and a tail
  biw2.second_order = true;
  t.push_back(biw2);
  t.push_back({"bilinear2x_w10", {{1, 2, 2, 10}}, [](const V& x) { return ops::upsample_bilinear2x(x[0]); },
               [](const RV& x) { return R::bilinear2x(x[0]); }});  // one 8-column adjoint block between the ends
  t.push_back({"bilinear2x_1x1", {{1, 2, 1, 1}}, [](const V& x) { return ops::upsample_bilinear2x(x[0]); },
               [](const RV& x) { return R::bilinear2x(x[0]); }});
  t.push_back({"concat_c", {{2, 1, 3, 3}, {2, 3, 3, 3}}, [](const V& x) { return ops::concat({x[0], x[1]}, 1); },
               [](const RV& x) { return R::concat({x[0], x[1]}, 1); }});
  t.push_back({"concat_n", {{1, 3, 17}, {2, 3, 17}}, [](const V& x) { return ops::concat({x[0], x[1]}, 0); },
               [](const RV& x) { return R::concat({x[0], x[1]}, 0); }});
  t.push_back({"narrow_c", {{2, 5, 3, 3}}, [](const V& x) { return ops::narrow(x[0], 1, 1, 3); },
               [](const RV& x) { return R::narrow(x[0], 1, 1, 3); }});
  t.push_back({"narrow_n", {{3, 4, 2}}, [](const V& x) { return ops::narrow(x[0], 0, 2, 1); },
               [](const RV& x) { return R::narrow(x[0], 0, 2, 1); }});
  t.push_back({"flip_w", {{2, 3, 4, 17}}, [](const V& x) { return ops::flip_w(x[0]); },
               [](const RV& x) { return R::flip_w(x[0]); }});
  t.push_back({"transpose01", {{3, 5, 2, 3}}, [](const V& x) { return ops::transpose01(x[0]); },
               [](const RV& x) {
                 R::T r{{5, 3, 2, 3}, R::Vec(90)};
                 for (int a = 0; a < 3; ++a)
                   for (int b = 0; b < 5; ++b)
                     for (int q = 0; q < 6; ++q) r.v[size_t((b * 3 + a) * 6 + q)] = x[0].v[size_t((a * 5 + b) * 6 + q)];
                 return r;
               }});
  t.push_back({"swap_pairs", {{4, 3, 1, 5}}, [](const V& x) { return ops::swap_pairs(x[0]); },
               [](const RV& x) {
                 R::T r = x[0];
                 for (int b = 0; b < 4; ++b)
                   for (int q = 0; q < 15; ++q) r.v[size_t(b * 15 + q)] = x[0].v[size_t((b ^ 1) * 15 + q)];
                 return r;
               }});
  return t;
}

void run_table(KernelFlavor f) {
  auto& rt = Runtime::get();
  KernelFlavor saved = rt.flavor();
  rt.set_flavor(f);
  unsigned seed = 1;
  for (const auto& c : table()) semm::test::check_op(c, seed++);
  rt.set_flavor(saved);
}
}  // namespace

TEST_CASE("every op against its double reference: CPU-shaped kernels") {
  std::printf("CPU-shaped kernels on %s\n", Runtime::get().info().name.c_str());
  run_table(KernelFlavor::Cpu);
}

TEST_CASE("every op against its double reference: GPU-shaped kernels") {
  std::printf("GPU-shaped kernels on %s\n", Runtime::get().info().name.c_str());
  run_table(KernelFlavor::Gpu);
}

// The CPU-shaped reductions (cl/reduce.cl: reduce_sum_runs / reduce_sum_cols) at sizes large
// enough to split every output into several partial sums, against a double sum. Kahan lanes keep
// the error near one rounding of the result; 1e-6 relative to sum|x| is ~100x that.
TEST_CASE("large reductions match a double-precision sum") {
  struct Case {
    Shape in, out;
  };
  const std::vector<Case> cases = {
      {{3, 5, 1, 20000}, {1, 5, 1, 1}},     // runs over N and S, 13 parts
      {{1, 1, 1, 100003}, {1, 1, 1, 1}},    // one long run, 24 parts
      {{2000, 2, 1, 17}, {1, 2, 1, 17}},    // columns over N (a partial 16-block), 7 parts
      {{40, 50, 1, 20}, {1, 1, 1, 20}},     // columns over N and C
      {{7, 33, 1, 40}, {7, 1, 1, 40}},      // columns over C, one part
      {{5, 3, 31, 65}, {5, 3, 1, 1}},       // runs over S only
  };
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> u(-1.f, 2.f);
  for (const auto& c : cases) {
    Tensor x = Tensor::empty(c.in);
    std::vector<float> h(x.numel());
    for (auto& v : h) v = u(gen);
    x.copy_from_host(h.data());
    std::vector<float> got = ops::sum_to(x, c.out).to_host();
    auto dim = [](const Shape& s, size_t a) { return a < s.size() ? s[a] : 1; };
    std::vector<double> ref(got.size(), 0.0), mag(got.size(), 0.0);
    for (int64_t n = 0; n < c.in[0]; ++n)
      for (int64_t ch = 0; ch < c.in[1]; ++ch)
        for (int64_t s = 0; s < c.in[2] * c.in[3]; ++s) {
          int64_t on = dim(c.out, 0) == 1 ? 0 : n, oc = dim(c.out, 1) == 1 ? 0 : ch,
                  os = c.out[2] * c.out[3] == 1 ? 0 : s;
          size_t o = size_t((on * c.out[1] + oc) * c.out[2] * c.out[3] + os);
          float v = h[size_t((n * c.in[1] + ch) * c.in[2] * c.in[3] + s)];
          ref[o] += v, mag[o] += std::fabs(v);
        }
    double worst = 0;
    for (size_t o = 0; o < got.size(); ++o) worst = std::max(worst, std::fabs(got[o] - ref[o]) / mag[o]);
    INFO("sum_to " << shape_str(c.in) << " -> " << shape_str(c.out));
    CHECK(worst < 1e-6);
  }
}
