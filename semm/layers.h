// SEMM / StyleGAN2 layers as functions of (parameters, inputs), written with the
// differentiable ops; parameter names are the original state-dict keys and the stored weights
// are the raw (unscaled) ones, with the equalised-learning-rate scales applied in the forward
// pass as the original does (spec §2).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "host/ops.h"

namespace semm {

using ParamMap = std::map<std::string, Tensor>;

// A view of the parameters under a key prefix ("G.HeadResnetBlock0.").
class Params {
 public:
  Params(const ParamMap& m, std::string prefix = "") : m_(&m), prefix_(std::move(prefix)) {}
  const Tensor& operator[](const std::string& name) const;  // throws naming the full key
  bool has(const std::string& name) const { return m_->count(prefix_ + name) > 0; }
  Params sub(const std::string& name) const { return Params(*m_, prefix_ + name + "."); }
  const std::string& prefix() const { return prefix_; }

 private:
  const ParamMap* m_;
  std::string prefix_;
};

// Fixed noise maps by NoiseInjection module path (without the trailing ".noise"); a missing
// entry falls back to fresh N(0,1) noise from the generator's RNG when one is given.
struct NoiseSource;

std::vector<float> make_blur_kernel(const std::vector<float>& k1d, float gain);  // outer(k,k)/sum * gain

namespace layers {
Tensor equal_linear(const Params& p, const Tensor& x, float lr_mul = 1.f, bool activate = false);
Tensor equal_conv2d(const Params& p, const Tensor& x, int stride, int pad);
Tensor fused_lrelu(const Params& p, const Tensor& x);
// down = 2 keeps every other output (what a following stride-2 1x1 convolution reads).
Tensor blur(const Tensor& x, const std::vector<float>& k1d, int p0, int p1, float up_factor = 1.f, bool reflect = false,
            int down = 1);

struct ConvLayerCfg {
  int k = 3;
  bool downsample = false;
  std::vector<float> blur_kernel{1, 3, 3, 1};
  bool bias = true, activate = true;
  int pad = -1;  // -1: the default of §2.4
  bool reflect = false;
};
Tensor conv_layer(const Params& p, const Tensor& x, const ConvLayerCfg& c);
Tensor resblock(const Params& p, const Tensor& x, const std::vector<float>& blur_kernel, bool reflect);

// ModulatedConv2d with SEMM's style-independent demodulation (§2.6).
Tensor modulated_conv(const Params& p, const Tensor& x, const Tensor& style, bool demodulate, bool upsample);
Tensor noise_injection(const Params& p, const Tensor& x, const Tensor& noise);  // x + noise_term
Tensor noise_term(const Params& p, const Tensor& noise);  // weight * noise
Tensor styled_conv(const Params& p, const Tensor& x, const Tensor& style, const Tensor& noise, bool upsample);
Tensor to_rgb(const Params& p, const Tensor& x, const Tensor& style, const Tensor& skip = Tensor());
Tensor generator_modulation(const Params& p, const Tensor& x, const Tensor& style);
// noises: {conv1 noise, conv2 noise}
Tensor resolution_preserving_resblock(const Params& p, const Tensor& x, const Tensor& style, const Tensor& n1,
                                      const Tensor& n2);
Tensor upsampling_resblock(const Params& p, const Tensor& x, const Tensor& style, const Tensor& n1, const Tensor& n2);
// MappingNetwork: cond concatenated before every layer, lr_mul 0.01, lrelu on every layer.
Tensor mapping_network(const Params& p, const Tensor& z, const Tensor& cond, int num_layers = 4, float lr_mul = 0.01f);
}  // namespace layers

}  // namespace semm
