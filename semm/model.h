// semm::Model: the inference-side public API (encode, decode, expression and age edits) with
// safetensors checkpoints whose tensor names are the original state-dict keys.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "host/rng.h"
#include "semm/config.h"
#include "semm/networks.h"
#include "semm/safetensors.h"

namespace semm {

enum class AgeUnit { Normalized, Years };  // normalised a in [0, 1] <-> 16 + 52 a years

class Model {
 public:
  // Fresh weights as the original initialises them (spec §2.11), from a seed.
  explicit Model(const SemmConfig& config, uint64_t seed = 0);
  // Loads weights and configuration from a safetensors checkpoint; every missing, unexpected or
  // mis-shaped tensor is reported (all of them, naming the file) instead of a partial load.
  static Model load(const std::string& path);
  // The same from a file already read (path names it in errors).
  static Model load(const std::string& path, const SafetensorsFile& f);
  // Weights of the golden fixture format (manifest.json + state_dict/*.f32).
  static Model from_fixture(const std::string& dir, const SemmConfig& config);
  // Writes weights (original shapes) + configuration metadata (+ extra metadata, + extra device
  // tensors as "extra.<name>") atomically, downloading one tensor at a time.
  void save(const std::string& path, const std::map<std::string, std::string>& extra_metadata = {},
            const std::map<std::string, Tensor>& extra_tensors = {}) const;

  const SemmConfig& config() const { return config_; }
  ParamMap& params() { return params_; }
  const ParamMap& params() const { return params_; }
  std::vector<Tensor> parameters(const std::string& net) const;  // "E", "G", "D", "TExp", "TAge"

  // ---- noise of G's 14 NoiseInjection modules ----
  // Fixed maps (1, 1, H, W) broadcast over the batch, drawn from a seed (deterministic inference).
  void set_fixed_noise(uint64_t seed);
  void load_noise(const std::string& path);  // tensor names = module paths ("G.HeadResnetBlock0.conv1.noise")
  void save_noise(const std::string& path) const;
  // Fresh N(0, 1) maps (B, 1, H, W) from rng on every decode (training).
  void use_random_noise(Rng* rng);
  // Any other noise source (e.g. maps a caller differentiates); an empty function restores the fixed maps.
  void set_noise_fn(NoiseFn fn) { custom_noise_ = std::move(fn); }
  NoiseFn noise_fn() const;

  // ---- inference ----
  Latent encode(const Tensor& x) const;  // x (B, 2, 256, 256): ch0 distance field, ch1 displacement
  Tensor decode(const Latent& z) const;  // (B, 2, 256, 256), ch0 clamped to [-0.1, 0]
  Latent transform_expression(const Latent& z, const Tensor& w29) const;        // (B, 29)
  Latent transform_expression(const Latent& z, const std::vector<float>& w) const;  // 29 or 51 weights, every sample
  Latent transform_expression(const Latent& z, const std::string& name) const;  // one of the 20 key expressions
  Latent transform_age(const Latent& z, float age, AgeUnit unit = AgeUnit::Normalized) const;
  Latent transform_age(const Latent& z, const Tensor& ages) const;  // (B, 1) normalised
  nets::DOutput discriminate(const Tensor& x, bool features = false) const;

  // host convenience: (B, 2, 256, 256) floats in, the same out
  Latent encode_host(const std::vector<float>& x, int batch) const;
  std::vector<float> decode_host(const Latent& z) const;

 private:
  SemmConfig config_;
  ParamMap params_;
  std::map<std::string, Tensor> fixed_noise_;
  Rng* random_noise_ = nullptr;
  NoiseFn custom_noise_;
};

float normalize_age(float years);  // (years - 16) / 52

}  // namespace semm
