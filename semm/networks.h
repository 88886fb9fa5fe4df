// The SEMM networks as functions of (parameters, config, inputs): encoder E, generator G,
// discriminator D, expression and age transformers (spec §3-§6).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "semm/config.h"
#include "semm/layers.h"

namespace semm {

struct Latent {
  Tensor sp;  // (B, 8, 8, 8) structure code
  Tensor gl;  // (B, global_code_ch) texture code
};

// Called with (module path, output) for every traced sub-module (batch element 0 is what the
// fixtures keep); empty = no tracing.
using TraceFn = std::function<void(const std::string&, const Tensor&)>;
// Noise for a NoiseInjection module ("G.HeadResnetBlock0.conv1.noise") of a given output shape.
using NoiseFn = std::function<Tensor(const std::string& module, const Shape& shape)>;

namespace nets {
std::vector<std::string> noise_modules(const SemmConfig& c);  // the 14 NoiseInjection paths of G, in call order

Latent encode(const ParamMap& p, const SemmConfig& c, const Tensor& x, const TraceFn& trace = {});
Tensor decode(const ParamMap& p, const SemmConfig& c, const Latent& z, const NoiseFn& noise, const TraceFn& trace = {});
Latent transform_expression(const ParamMap& p, const SemmConfig& c, const Latent& z, const Tensor& exp29);
Latent transform_age(const ParamMap& p, const SemmConfig& c, const Latent& z, const Tensor& age);  // age (B, 1)

struct DOutput {
  Tensor logits;               // (B, 27)
  std::vector<Tensor> features;  // f1..f7 (outputs of convs.0..6) when asked for
};
DOutput discriminate(const ParamMap& p, const SemmConfig& c, const Tensor& x, bool features = false);
// pred_exp[b] = logits[b, exp_idx[b]], pred_age[b] = logits[b, n_exp + age_idx[b]]; both (B)
std::pair<Tensor, Tensor> select_heads(const SemmConfig& c, const Tensor& logits, const std::vector<int>& exp_idx,
                                       const std::vector<int>& age_idx);
// age group of a normalised age: argmin_j |a - (j + 0.5) / n_age|
int age_group(const SemmConfig& c, float age);
}  // namespace nets

}  // namespace semm
