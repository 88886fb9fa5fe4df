#include "semm/model.h"

#include <cmath>
#include <set>
#include <stdexcept>

#include "semm/expressions.h"
#include "semm/fixture.h"

namespace semm {

float normalize_age(float years) { return (years - 16.f) / 52.f; }

Model::Model(const SemmConfig& config, uint64_t seed) : config_(config) {
  Rng rng(seed);
  for (auto& s : param_specs(config_)) {
    Tensor t;
    switch (s.init) {
      case Init::Normal: t = rng.normal(s.shape); break;
      case Init::NormalLrMul: t = rng.normal(s.shape, 0.f, 1.f / config_.t_lr_mul); break;
      case Init::Zeros: t = Tensor::zeros(s.shape); break;
      case Init::Ones: t = Tensor::full(s.shape, 1.f); break;
    }
    params_[s.name] = t.set_requires_grad(true);
  }
  set_fixed_noise(seed + 1);
}

static Model from_tensors(const std::string& path, const SemmConfig& c,
                          const std::function<const HostTensor*(const std::string&)>& get, const std::set<std::string>& names,
                          const std::set<std::string>& allowed_extra) {
  Model m(c, 0);
  std::string errors;
  std::set<std::string> used;
  for (auto& s : param_specs(c)) {
    const HostTensor* t = get(s.name);
    if (!t) {
      errors += "\n  missing tensor '" + s.name + "' " + shape_str(s.torch_shape);
      continue;
    }
    used.insert(s.name);
    if (t->shape != s.torch_shape && t->shape != s.shape) {
      errors += "\n  tensor '" + s.name + "' has shape " + shape_str(t->shape) + ", expected " + shape_str(s.torch_shape);
      continue;
    }
    m.params()[s.name].copy_from_host(t->data.data());
  }
  for (auto& n : names)
    if (!used.count(n) && !allowed_extra.count(n) && n.rfind("extra.", 0) != 0)
      errors += "\n  unexpected tensor '" + n + "'";
  if (!errors.empty()) throw std::runtime_error(path + ": checkpoint does not match configuration '" + c.name + "':" + errors);
  return m;
}

Model Model::load(const std::string& path) { return load(path, read_safetensors(path)); }

Model Model::load(const std::string& path, const SafetensorsFile& f) {
  SemmConfig c;
  try {
    c = SemmConfig::from_metadata(f.metadata);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  std::set<std::string> names;
  for (auto& [n, t] : f.tensors) names.insert(n);
  return from_tensors(path, c, [&](const std::string& n) -> const HostTensor* {
    auto it = f.tensors.find(n);
    return it == f.tensors.end() ? nullptr : &it->second;
  }, names, {});
}

Model Model::from_fixture(const std::string& dir, const SemmConfig& c) {
  Fixture fx(dir);
  std::map<std::string, HostTensor> cache;
  std::set<std::string> names;
  for (auto& s : param_specs(c))
    if (fx.has("state_dict/" + s.name)) {
      cache[s.name] = {fx.shape("state_dict/" + s.name), fx.host("state_dict/" + s.name)};
      names.insert(s.name);
    }
  Model m = from_tensors(dir, c, [&](const std::string& n) -> const HostTensor* {
    auto it = cache.find(n);
    return it == cache.end() ? nullptr : &it->second;
  }, names, {});
  if (fx.has("noise/" + nets::noise_modules(c)[0])) {
    m.fixed_noise_.clear();
    for (auto& n : nets::noise_modules(c)) m.fixed_noise_[n] = fx.tensor("noise/" + n);
  }
  return m;
}

void Model::save(const std::string& path, const std::map<std::string, std::string>& extra_metadata,
                 const std::map<std::string, Tensor>& extra_tensors) const {
  std::map<std::string, std::string> meta = config_.to_metadata();
  meta["format"] = "semm-cpp";
  for (auto& [k, v] : extra_metadata) meta[k] = v;
  std::map<std::string, TensorSource> src;
  for (auto& s : param_specs(config_)) {
    const Tensor& t = params_.at(s.name);
    src[s.name] = {s.torch_shape, nullptr, [&t] { return t.to_host(); }};
  }
  for (auto& [k, t] : extra_tensors) src["extra." + k] = {t.shape(), nullptr, [&t = t] { return t.to_host(); }};
  write_safetensors_streamed(path, meta, src);
}

std::vector<Tensor> Model::parameters(const std::string& net) const {
  std::vector<Tensor> out;
  for (auto& s : param_specs(config_))
    if (s.name.compare(0, net.size() + 1, net + ".") == 0) out.push_back(params_.at(s.name));
  return out;
}

static int64_t noise_res(const SemmConfig& c, const std::string& m) {
  if (m.find("HeadResnetBlock") != std::string::npos) return c.sp_res();
  auto p = m.find("UpsamplingResBlock");
  return std::stoll(m.substr(p + 18));
}

void Model::set_fixed_noise(uint64_t seed) {
  Rng rng(seed);
  fixed_noise_.clear();
  for (auto& m : nets::noise_modules(config_)) {
    int64_t r = noise_res(config_, m);
    fixed_noise_[m] = rng.normal({1, 1, r, r});
  }
  random_noise_ = nullptr;
}

void Model::load_noise(const std::string& path) {
  SafetensorsFile f = read_safetensors(path);
  std::map<std::string, Tensor> maps;
  for (auto& m : nets::noise_modules(config_)) {
    auto it = f.tensors.find(m);
    if (it == f.tensors.end()) throw std::runtime_error(path + ": no noise map '" + m + "'");
    int64_t r = noise_res(config_, m);
    if (it->second.shape != Shape{1, 1, r, r})
      throw std::runtime_error(path + ": noise map '" + m + "' has shape " + shape_str(it->second.shape) + ", expected " +
                               shape_str({1, 1, r, r}));
    maps[m] = Tensor::from_host(it->second.data, {1, 1, r, r});
  }
  fixed_noise_ = maps;
  random_noise_ = nullptr;
}

void Model::save_noise(const std::string& path) const {
  SafetensorsFile f;
  for (auto& [m, t] : fixed_noise_) f.tensors[m] = {t.shape(), t.to_host()};
  write_safetensors(path, f);
}

void Model::use_random_noise(Rng* rng) { random_noise_ = rng; }

NoiseFn Model::noise_fn() const {
  if (custom_noise_) return custom_noise_;
  if (random_noise_) {
    Rng* rng = random_noise_;
    return [rng](const std::string&, const Shape& s) { return rng->normal(s); };
  }
  const auto* maps = &fixed_noise_;
  return [maps](const std::string& m, const Shape& s) {
    auto it = maps->find(m);
    if (it == maps->end()) throw std::runtime_error("no fixed noise for " + m);
    if (it->second.dim(2) != s[2]) throw std::runtime_error("fixed noise for " + m + " has the wrong size");
    return it->second;
  };
}

Latent Model::encode(const Tensor& x) const { return nets::encode(params_, config_, x); }
Tensor Model::decode(const Latent& z) const { return nets::decode(params_, config_, z, noise_fn()); }

Latent Model::transform_expression(const Latent& z, const Tensor& w29) const {
  return nets::transform_expression(params_, config_, z, w29);
}

Latent Model::transform_expression(const Latent& z, const std::vector<float>& w) const {
  std::vector<float> w29 = w.size() == size_t(kNumBlendshapes) ? weights51_to_29(w) : w;
  if (w29.size() != size_t(kExpCondDim))
    throw std::invalid_argument("expression weights: expected 29 (model) or 51 (FaceScape) values, got " +
                                std::to_string(w.size()));
  int64_t B = z.sp.dim(0);
  std::vector<float> rows;
  for (int64_t b = 0; b < B; ++b) rows.insert(rows.end(), w29.begin(), w29.end());
  return transform_expression(z, Tensor::from_host(rows, {B, kExpCondDim}));
}

Latent Model::transform_expression(const Latent& z, const std::string& name) const {
  return transform_expression(z, expression_weights29(expression_index(name)));
}

Latent Model::transform_age(const Latent& z, float age, AgeUnit unit) const {
  float a = unit == AgeUnit::Years ? normalize_age(age) : age;
  if (unit == AgeUnit::Years && (age < 16.f || age > 68.f))
    throw std::invalid_argument("age " + std::to_string(age) + " years is outside the trained range 16..68");
  if (unit == AgeUnit::Normalized && (a < 0.f || a > 1.f))
    throw std::invalid_argument("normalised age " + std::to_string(a) + " is outside [0, 1]");
  int64_t B = z.sp.dim(0);
  return transform_age(z, Tensor::full({B, 1}, a));
}

Latent Model::transform_age(const Latent& z, const Tensor& ages) const {
  return nets::transform_age(params_, config_, z, ages);
}

nets::DOutput Model::discriminate(const Tensor& x, bool features) const {
  return nets::discriminate(params_, config_, x, features);
}

Latent Model::encode_host(const std::vector<float>& x, int batch) const {
  return encode(Tensor::from_host(x, {batch, config_.input_nc, config_.crop_size, config_.crop_size}));
}

std::vector<float> Model::decode_host(const Latent& z) const { return decode(z).to_host(); }

}  // namespace semm
