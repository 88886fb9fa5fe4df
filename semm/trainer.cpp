#include "semm/trainer.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace semm {

using namespace ops;

Trainer::Trainer(Model& model, const TrainerOptions& opt) : m_(model), opt_(opt), rng_(opt.seed * 2 + 1) {
  for (auto& s : param_specs(m_.config())) {
    bool d = s.name[0] == 'D';
    bool tage = s.name.rfind("TAge.", 0) == 0;
    if (d) {
      d_params_.push_back(m_.params().at(s.name));
      d_names_.push_back(s.name);
    } else if (!(tage && opt_.freeze_tage)) {
      g_params_.push_back(m_.params().at(s.name));
      g_names_.push_back(s.name);
    }
  }
  // spec §1.4: G group (E + G + TExp [+ TAge]) and D with the 16/17 lazy-regularisation correction
  opt_g_.add_group(g_params_, opt_.lr, 0.f, 0.99f, 1e-8f);
  double c = double(opt_.r1_every) / double(opt_.r1_every + 1);
  opt_d_.add_group(d_params_, float(opt_.lr * c), 0.f, float(std::pow(0.99, c)), 1e-8f);
  m_.use_random_noise(&rng_);
}

// Sets the gradients, checks them (one read-back with the losses), and steps.
float Trainer::apply(Adam& opt, const std::vector<Tensor>& params, const std::vector<Tensor>& grads) {
  Tensor sq;
  for (size_t i = 0; i < params.size(); ++i) {
    params[i].set_grad(grads[i].detach());
    Tensor s = sum_all(square(grads[i].detach()));
    sq = sq.defined() ? add(sq, s) : s;
  }
  float g2 = sq.item();
  if (!std::isfinite(g2)) throw NonFiniteError("non-finite gradient (squared norm " + std::to_string(g2) + ")");
  opt.step();
  return g2;
}

static void check_finite(const std::map<std::string, float>& v, long call) {
  for (auto& [k, x] : v)
    if (!std::isfinite(x))
      throw NonFiniteError("non-finite loss " + k + " = " + std::to_string(x) + " at call " + std::to_string(call));
}

StepReport Trainer::d_step(const TrainBatch& b) {
  StepReport r;
  auto ages = rng_.uniform_host(size_t(b.batch()));
  LossTerms lt = discriminator_losses(m_, b, ages);
  r.losses = lt.values();
  check_finite(r.losses, calls_);
  r.grad_sq = apply(opt_d_, d_params_, grad({lt.total}, d_params_));
  ++d_steps_;
  if (d_steps_ % opt_.r1_every == 0) {  // lazy R1 after the normal D update (§8.5)
    Tensor r1 = r1_penalty(m_, b);
    Tensor loss = scale(mean_all(r1), opt_.r1_weight);
    auto v = concat({mean_all(r1.detach()), loss.detach()}, 0).to_host();
    r.losses["D_R1"] = v[0];
    r.losses["r1_total"] = v[1];
    check_finite(r.losses, calls_);
    r.grad_sq += apply(opt_d_, d_params_, grad({loss}, d_params_));
    r.r1 = true;
  }
  return r;
}

StepReport Trainer::g_step(const TrainBatch& b) {
  StepReport r;
  r.generator = true;
  auto ages = rng_.uniform_host(size_t(b.batch()));
  LossTerms lt = generator_losses(m_, b, ages);
  r.losses = lt.values();
  check_finite(r.losses, calls_);
  r.grad_sq = apply(opt_g_, g_params_, grad({lt.total}, g_params_));
  return r;
}

StepReport Trainer::step(const TrainBatch& b) {
  StepReport r = calls_ % 2 == 0 ? d_step(b) : g_step(b);
  ++calls_;
  return r;
}

void Trainer::save(const std::string& path, const std::map<std::string, std::string>& meta) const {
  SafetensorsFile extra;
  extra.metadata = meta;
  extra.metadata["calls"] = std::to_string(calls_);
  extra.metadata["d_steps"] = std::to_string(d_steps_);
  extra.metadata["rng_seed"] = std::to_string(rng_.seed());
  extra.metadata["rng_offset"] = std::to_string(rng_.offset());
  extra.metadata["freeze_tage"] = opt_.freeze_tage ? "1" : "0";
  for (auto* o : {&opt_g_, &opt_d_}) {
    const char* tag = o == &opt_g_ ? "adam_g" : "adam_d";
    const AdamGroup& g = o->groups()[0];
    extra.metadata[std::string(tag) + "_step"] = std::to_string(g.step);
    const auto& names = o == &opt_g_ ? g_names_ : d_names_;
    for (size_t i = 0; i < g.m.size(); ++i) {
      extra.tensors[std::string(tag) + ".m." + names[i]] = {g.m[i].shape(), g.m[i].to_host()};
      extra.tensors[std::string(tag) + ".v." + names[i]] = {g.v[i].shape(), g.v[i].to_host()};
    }
  }
  m_.save(path, extra);
}

std::map<std::string, std::string> Trainer::load(const std::string& path) {
  SafetensorsFile f = read_safetensors(path);
  Model loaded = Model::load(path);  // validates every weight
  if (loaded.config().to_metadata() != m_.config().to_metadata())
    throw std::runtime_error(path + ": checkpoint configuration differs from the run's");
  for (auto& [n, t] : m_.params()) t.copy_from(loaded.params().at(n));
  auto need = [&](const std::string& k) {
    auto it = f.metadata.find(k);
    if (it == f.metadata.end()) throw std::runtime_error(path + ": not a training checkpoint (no '" + k + "')");
    return it->second;
  };
  if ((need("freeze_tage") == "1") != opt_.freeze_tage)
    throw std::runtime_error(path + ": checkpoint was written with a different --freeze-tage setting");
  calls_ = std::stol(need("calls"));
  d_steps_ = std::stol(need("d_steps"));
  rng_.set_state(std::stoull(need("rng_seed")), std::stoull(need("rng_offset")));
  for (auto* o : {&opt_g_, &opt_d_}) {
    const char* tag = o == &opt_g_ ? "adam_g" : "adam_d";
    AdamGroup& g = o->groups()[0];
    g.step = std::stol(need(std::string(tag) + "_step"));
    g.m.clear(), g.v.clear();
    if (g.step == 0) continue;
    const auto& names = o == &opt_g_ ? g_names_ : d_names_;
    for (auto& n : names) {
      for (const char* mv : {".m.", ".v."}) {
        auto it = f.tensors.find("extra." + std::string(tag) + mv + n);
        if (it == f.tensors.end()) throw std::runtime_error(path + ": missing optimiser state for " + n);
        Tensor t = Tensor::from_host(it->second.data, it->second.shape);
        (mv[1] == 'm' ? g.m : g.v).push_back(t);
      }
    }
  }
  std::map<std::string, std::string> meta;
  for (auto& [k, v] : f.metadata) meta[k] = v;
  return meta;
}

}  // namespace semm
