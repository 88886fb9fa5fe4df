// Parity with the original implementation: every per-layer case of
// ../shared/golden/small/units/ rebuilt from our ops; outputs and every input / parameter
// gradient within 1e-4 relative + 1e-5 absolute (of the fixture's max |value|).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include "semm/fixture.h"
#include "semm/layers.h"
#include "test_util.h"

using namespace semm;
using namespace semm::layers;

namespace {
using In = std::vector<Tensor>;
using Fn = std::function<Tensor(const Params&, const In&, const ParamMap& noise)>;

Tensor blur_k(const Tensor& x, std::vector<float> k, int p0, int p1, float up, bool refl) {
  return blur(x, k, p0, p1, up, refl);
}

std::map<std::string, Fn> cases() {
  std::map<std::string, Fn> c;
  c["equal_linear"] = [](const Params& p, const In& x, const ParamMap&) { return equal_linear(p, x[0]); };
  c["equal_linear_lrmul_lrelu"] = [](const Params& p, const In& x, const ParamMap&) {
    return equal_linear(p, x[0], 0.01f, true);
  };
  c["equal_conv2d"] = [](const Params& p, const In& x, const ParamMap&) { return equal_conv2d(p, x[0], 1, 1); };
  c["equal_conv2d_s2_nobias"] = [](const Params& p, const In& x, const ParamMap&) { return equal_conv2d(p, x[0], 2, 0); };
  c["conv_layer"] = [](const Params& p, const In& x, const ParamMap&) { return conv_layer(p, x[0], {}); };
  c["conv_layer_refpad"] = [](const Params& p, const In& x, const ParamMap&) {
    ConvLayerCfg k;
    k.reflect = true;
    return conv_layer(p, x[0], k);
  };
  c["conv_layer_down_refpad_k121"] = [](const Params& p, const In& x, const ParamMap&) {
    ConvLayerCfg k;
    k.downsample = true, k.blur_kernel = {1, 2, 1}, k.reflect = true;
    return conv_layer(p, x[0], k);
  };
  c["conv_layer_down_k1331"] = [](const Params& p, const In& x, const ParamMap&) {
    ConvLayerCfg k;
    k.downsample = true;
    return conv_layer(p, x[0], k);
  };
  c["conv_layer_down_k1_pad0"] = [](const Params& p, const In& x, const ParamMap&) {
    ConvLayerCfg k;
    k.downsample = true, k.blur_kernel = {1}, k.pad = 0;
    return conv_layer(p, x[0], k);
  };
  c["resblock_encoder"] = [](const Params& p, const In& x, const ParamMap&) { return resblock(p, x[0], {1, 2, 1}, true); };
  c["resblock_discriminator"] = [](const Params& p, const In& x, const ParamMap&) {
    return resblock(p, x[0], {1, 3, 3, 1}, false);
  };
  c["modconv_demod"] = [](const Params& p, const In& x, const ParamMap&) { return modulated_conv(p, x[0], x[1], true, false); };
  c["modconv_demod_up"] = [](const Params& p, const In& x, const ParamMap&) { return modulated_conv(p, x[0], x[1], true, true); };
  c["modconv_nodemod_k1"] = [](const Params& p, const In& x, const ParamMap&) {
    return modulated_conv(p, x[0], x[1], false, false);
  };
  c["styled_conv_noise"] = [](const Params& p, const In& x, const ParamMap& n) {
    return styled_conv(p, x[0], x[1], n.at("noise"), false);
  };
  c["styled_conv_up_noise"] = [](const Params& p, const In& x, const ParamMap& n) {
    return styled_conv(p, x[0], x[1], n.at("noise"), true);
  };
  c["torgb"] = [](const Params& p, const In& x, const ParamMap&) { return to_rgb(p, x[0], x[1]); };
  c["torgb_skip"] = [](const Params& p, const In& x, const ParamMap&) { return to_rgb(p, x[0], x[1], x[2]); };
  c["upfirdn2d_blur_pad21_k1331"] = [](const Params&, const In& x, const ParamMap&) {
    return blur_k(x[0], {1, 3, 3, 1}, 2, 1, 1.f, false);
  };
  c["upfirdn2d_up2_down2_pad12_k121"] = [](const Params&, const In& x, const ParamMap&) {
    return ops::upfirdn2d(x[0], make_blur_kernel({1, 2, 1}, 1.f), 3, 3, 2, 2, 1, 2, 1, 2);
  };
  c["blur_up_k1331"] = [](const Params&, const In& x, const ParamMap&) { return blur_k(x[0], {1, 3, 3, 1}, 1, 1, 2.f, false); };
  c["blur_reflect_k121"] = [](const Params&, const In& x, const ParamMap&) { return blur_k(x[0], {1, 2, 1}, 2, 1, 1.f, true); };
  c["upsample2_k1331"] = [](const Params&, const In& x, const ParamMap&) {
    return ops::upfirdn2d(x[0], make_blur_kernel({1, 3, 3, 1}, 4.f), 4, 4, 2, 1, 2, 1, 2, 1);
  };
  c["downsample2_k1331"] = [](const Params&, const In& x, const ParamMap&) {
    return ops::upfirdn2d(x[0], make_blur_kernel({1, 3, 3, 1}, 1.f), 4, 4, 1, 2, 1, 1, 1, 1);
  };
  c["fused_lrelu_4d"] = [](const Params& p, const In& x, const ParamMap&) { return fused_lrelu(p, x[0]); };
  c["fused_lrelu_2d"] = [](const Params& p, const In& x, const ParamMap&) { return fused_lrelu(p, x[0]); };
  c["normalize"] = [](const Params&, const In& x, const ParamMap&) { return ops::normalize_channels(x[0]); };
  c["generator_modulation"] = [](const Params& p, const In& x, const ParamMap&) { return generator_modulation(p, x[0], x[1]); };
  c["resolution_preserving_resblock"] = [](const Params& p, const In& x, const ParamMap& n) {
    return resolution_preserving_resblock(p, x[0], x[1], n.at("conv1.noise"), n.at("conv2.noise"));
  };
  c["upsampling_resblock"] = [](const Params& p, const In& x, const ParamMap& n) {
    return upsampling_resblock(p, x[0], x[1], n.at("conv1.noise"), n.at("conv2.noise"));
  };
  c["mapping_network"] = [](const Params& p, const In& x, const ParamMap&) { return mapping_network(p, x[0], x[1]); };
  return c;
}

double rel_err(const std::vector<float>& got, const std::vector<float>& want) {
  double m = 0, e = 0;
  for (float w : want) m = std::max(m, double(std::fabs(w)));
  for (size_t i = 0; i < got.size(); ++i) e = std::max(e, double(std::fabs(got[i] - want[i])));
  return e / (1e-4 * m + 1e-5);  // 1.0 = at the tolerance
}
}  // namespace

TEST_CASE("golden units: every layer case matches the original (outputs and gradients)") {
  SEMM_REQUIRE_SHARED("golden units");
  Fixture fx(semm::test::shared_dir() + "/golden/small");
  auto table = cases();
  int checked = 0;
  for (const auto& [name, fn] : table) {
    INFO("unit case " << name);
    std::string base = "units/" + name + "/";
    REQUIRE_MESSAGE(fx.has(base + "out"), "fixture missing for " << name);
    ParamMap params, noise;
    for (auto& n : fx.names(base + "param/")) {
      std::string key = n.substr(base.size() + 6);
      if (key == "kernel" || (key.size() > 7 && key.compare(key.size() - 7, 7, ".kernel") == 0)) continue;  // blur buffers: we build them
      params[key] = fx.tensor(n, true);
    }
    for (auto& n : fx.names(base + "noise/")) noise[n.substr(base.size() + 6)] = fx.tensor(n);
    In in;
    for (int i = 0; fx.has(base + "in" + std::to_string(i)); ++i) in.push_back(fx.tensor(base + "in" + std::to_string(i), true));
    Tensor out = fn(Params(params), in, noise);
    REQUIRE(out.shape() == squeeze_to_rank4(fx.shape(base + "out")));
    double worst = rel_err(out.to_host(), fx.host(base + "out"));
    std::string worst_name = "out";
    CHECK_MESSAGE(worst <= 1.0, name << " out error " << worst);
    backward(out, fx.tensor(base + "grad_out"));
    for (size_t i = 0; i < in.size(); ++i) {
      std::string g = base + "grad_in" + std::to_string(i);
      if (!fx.has(g)) continue;
      REQUIRE(in[i].grad().defined());
      double e = rel_err(in[i].grad().to_host(), fx.host(g));
      CHECK_MESSAGE(e <= 1.0, name << " grad_in" << i << " error " << e);
      if (e > worst) worst = e, worst_name = "grad_in" + std::to_string(i);
    }
    for (auto& [key, t] : params) {
      std::string g = base + "grad_param/" + key;
      REQUIRE_MESSAGE(fx.has(g), "no fixture gradient for " << key);
      REQUIRE_MESSAGE(t.grad().defined(), name << ": no gradient reached " << key);
      double e = rel_err(t.grad().to_host(), fx.host(g));
      CHECK_MESSAGE(e <= 1.0, name << " grad of " << key << " error " << e);
      if (e > worst) worst = e, worst_name = "grad " + key;
    }
    std::printf("  %-34s worst %.3f x tolerance (%s)\n", name.c_str(), worst, worst_name.c_str());
    ++checked;
  }
  CHECK(checked == int(table.size()));
}
