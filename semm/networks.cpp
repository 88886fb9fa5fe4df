#include "semm/networks.h"

#include <cmath>
#include <stdexcept>

namespace semm::nets {

using namespace ops;
using namespace layers;

std::vector<std::string> noise_modules(const SemmConfig& c) {
  std::vector<std::string> n;
  for (int i = 0; i < c.netG_num_base_resnet_layers; ++i)
    for (const char* k : {".conv1.noise", ".conv2.noise"}) n.push_back("G.HeadResnetBlock" + std::to_string(i) + k);
  for (int res = c.sp_res() * 2; res <= c.crop_size; res *= 2)
    for (const char* k : {".conv1.noise", ".conv2.noise"}) n.push_back("G.UpsamplingResBlock" + std::to_string(res) + k);
  return n;
}

namespace {
void tr(const TraceFn& t, const std::string& name, const Tensor& x) {
  if (t) t(name, x);
}
}  // namespace

Latent encode(const ParamMap& pm, const SemmConfig& c, const Tensor& x, const TraceFn& trace) {
  if (x.rank() != 4 || x.dim(1) != c.input_nc || x.dim(2) != c.crop_size || x.dim(3) != c.crop_size)
    throw std::invalid_argument("encode: expected (B, " + std::to_string(c.input_nc) + ", " +
                                std::to_string(c.crop_size) + ", " + std::to_string(c.crop_size) + "), got " +
                                shape_str(x.shape()));
  Params E(pm, "E.");
  ConvLayerCfg k1;
  k1.k = 1;
  Tensor h = conv_layer(E.sub("FromRGB"), x, k1);
  tr(trace, "FromRGB", h);
  for (int i = 0; i < c.netE_num_downsampling_sp; ++i) {
    std::string n = "ResBlockDownBy" + std::to_string(1 << i);
    h = resblock(E.sub("DownToSpatialCode").sub(n), h, {1, 2, 1}, true);
    tr(trace, "DownToSpatialCode." + n, h);
  }
  tr(trace, "DownToSpatialCode", h);
  Tensor sp = conv_layer(E.sub("ToSpatialCode").sub("0"), h, k1);
  tr(trace, "ToSpatialCode.0", sp);
  ConvLayerCfg lin1 = k1;
  lin1.activate = false;
  sp = conv_layer(E.sub("ToSpatialCode").sub("1"), sp, lin1);
  tr(trace, "ToSpatialCode.1", sp);
  tr(trace, "ToSpatialCode", sp);
  Tensor g = h;
  for (int i = 0; i < c.netE_num_downsampling_gl; ++i) {
    std::string n = "ConvLayerDownBy" + std::to_string(1 << (c.netE_num_downsampling_sp + i));
    ConvLayerCfg d;
    d.downsample = true, d.blur_kernel = {1}, d.pad = 0;
    g = conv_layer(E.sub("DownToGlobalCode").sub(n), g, d);
    tr(trace, "DownToGlobalCode." + n, g);
  }
  tr(trace, "DownToGlobalCode", g);
  g = mean(g, {2, 3}, true);
  g = reshape(g, {g.dim(0), g.dim(1)});
  g = equal_linear(E.sub("ToGlobalCode").sub("0"), g);
  tr(trace, "ToGlobalCode.0", g);
  tr(trace, "ToGlobalCode", g);
  return {normalize_channels(sp), normalize_channels(g)};
}

Tensor decode(const ParamMap& pm, const SemmConfig& c, const Latent& z, const NoiseFn& noise, const TraceFn& trace) {
  Params G(pm, "G.");
  Tensor sp = normalize_channels(z.sp), gl = normalize_channels(z.gl);
  Tensor x = generator_modulation(G.sub("SpatialCodeModulation"), sp, gl);
  tr(trace, "SpatialCodeModulation", x);
  auto nz = [&](const std::string& block, const char* conv, int64_t h) {
    std::string m = "G." + block + "." + conv + ".noise";
    return noise(m, {x.dim(0), 1, h, h});
  };
  for (int i = 0; i < c.netG_num_base_resnet_layers; ++i) {
    std::string b = "HeadResnetBlock" + std::to_string(i);
    int64_t h = x.dim(2);
    x = resolution_preserving_resblock(G.sub(b), x, gl, nz(b, "conv1", h), nz(b, "conv2", h));
    tr(trace, b, x);
  }
  for (int res = c.sp_res() * 2; res <= c.crop_size; res *= 2) {
    std::string b = "UpsamplingResBlock" + std::to_string(res);
    x = upsampling_resblock(G.sub(b), x, gl, nz(b, "conv1", res), nz(b, "conv2", res));
    tr(trace, b, x);
  }
  Tensor y = to_rgb(G.sub("ToRGB"), x, gl);
  tr(trace, "ToRGB", y);
  // truncate_distance: the distance channel lives in [(0 - 1) / 10, (1 - 1) / 10]
  Tensor df = clamp(narrow(y, 1, 0, 1), -0.1f, 0.f);
  return concat({df, narrow(y, 1, 1, y.dim(1) - 1)}, 1);
}

Latent transform_expression(const ParamMap& pm, const SemmConfig& c, const Latent& z, const Tensor& exp29) {
  if (exp29.rank() != 2 || exp29.dim(1) != c.exp_cond_dim || exp29.dim(0) != z.sp.dim(0))
    throw std::invalid_argument("transform_expression: expected expression weights (" + std::to_string(z.sp.dim(0)) +
                                ", " + std::to_string(c.exp_cond_dim) + "), got " + shape_str(exp29.shape()));
  Tensor d = mapping_network(Params(pm, "TExp.mapping."), z.sp, exp29, c.t_num_layers, c.t_lr_mul);
  return {add(z.sp, d), z.gl};
}

Latent transform_age(const ParamMap& pm, const SemmConfig& c, const Latent& z, const Tensor& age) {
  if (age.rank() != 2 || age.dim(1) != 1 || age.dim(0) != z.sp.dim(0))
    throw std::invalid_argument("transform_age: expected ages (" + std::to_string(z.sp.dim(0)) + ", 1), got " +
                                shape_str(age.shape()));
  Tensor ds = mapping_network(Params(pm, "TAge.mapping."), z.sp, age, c.t_num_layers, c.t_lr_mul);
  Tensor dg = mapping_network(Params(pm, "TAge.mapping_global."), z.gl, age, c.t_num_layers, c.t_lr_mul);
  return {add(z.sp, ds), add(z.gl, dg)};
}

DOutput discriminate(const ParamMap& pm, const SemmConfig& c, const Tensor& x, bool features) {
  Params D(pm, "D.stylegan2_D.");
  DOutput out;
  ConvLayerCfg k1;
  k1.k = 1;
  Tensor h = conv_layer(D.sub("convs").sub("0"), x, k1);
  if (features) out.features.push_back(h);
  int i = 1;
  for (int res = c.crop_size; res > 4; res /= 2, ++i) {
    h = resblock(D.sub("convs").sub(std::to_string(i)), h, {1, 3, 3, 1}, false);
    if (features) out.features.push_back(h);
  }
  h = conv_layer(D.sub("final_conv"), h, ConvLayerCfg{});
  h = reshape(h, {h.dim(0), h.numel() / h.dim(0)});
  h = equal_linear(D.sub("final_linear").sub("0"), h, 1.f, true);
  out.logits = equal_linear(D.sub("final_linear").sub("1"), h);
  return out;
}

std::pair<Tensor, Tensor> select_heads(const SemmConfig& c, const Tensor& logits, const std::vector<int>& exp_idx,
                                       const std::vector<int>& age_idx) {
  int64_t B = logits.dim(0), K = logits.dim(1);
  if (int64_t(exp_idx.size()) != B || int64_t(age_idx.size()) != B)
    throw std::invalid_argument("select_heads: one expression and one age index per sample");
  std::vector<float> oe(size_t(B * K), 0.f), oa(size_t(B * K), 0.f);
  for (int64_t b = 0; b < B; ++b) {
    if (exp_idx[size_t(b)] < 0 || exp_idx[size_t(b)] >= c.n_exp || age_idx[size_t(b)] < 0 || age_idx[size_t(b)] >= c.n_age)
      throw std::invalid_argument("select_heads: index out of range");
    oe[size_t(b * K + exp_idx[size_t(b)])] = 1.f;
    oa[size_t(b * K + c.n_exp + age_idx[size_t(b)])] = 1.f;
  }
  Tensor pe = sum(mul(logits, Tensor::from_host(oe, {B, K})), {1});
  Tensor pa = sum(mul(logits, Tensor::from_host(oa, {B, K})), {1});
  return {pe, pa};
}

int age_group(const SemmConfig& c, float age) {
  int best = 0;
  float bd = 1e30f;
  for (int j = 0; j < c.n_age; ++j) {
    float centre = float((j + 0.5) / c.n_age);  // float32 like the original's buffer
    float d = std::fabs(age - centre);
    if (d < bd) bd = d, best = j;
  }
  return best;
}

}  // namespace semm::nets
