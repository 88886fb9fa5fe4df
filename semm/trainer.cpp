#include "semm/trainer.h"

#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "semm/distributed.h"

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
  chunk_pairs_ = opt_.chunk_pairs;
  local_ = opt_.local_chunks;
  if (local_.empty())
    for (size_t i = 0; i < std::max<size_t>(chunk_pairs_.size(), 1); ++i) local_.push_back(int(i));
  for (int p : chunk_pairs_) total_pairs_ += p;
  for (size_t i = 0; i < std::max<size_t>(chunk_pairs_.size(), 1); ++i)
    noise_rng_.emplace_back(opt_.seed * 2 + 2 + 0x9E3779B97F4A7C15ull * (i + 1));
}

static void check_finite(const std::map<std::string, float>& v, long call) {
  for (auto& [k, x] : v)
    if (!std::isfinite(x))
      throw NonFiniteError("non-finite loss " + k + " = " + std::to_string(x) + " at call " + std::to_string(call));
}

void Trainer::run_chunks(const std::vector<TrainBatch>& chunks, Adam& opt, const std::vector<Tensor>& params,
                         bool draw_ages, const ChunkLoss& loss, StepReport& r) {
  if (chunks.size() != local_.size())
    throw std::invalid_argument("trainer: " + std::to_string(chunks.size()) + " chunks for " + std::to_string(local_.size()) +
                                " local chunks");
  // global target ages, identical on every rank; each chunk takes its rows
  int global_rows = chunk_pairs_.empty() ? chunks[0].batch() : 2 * total_pairs_;
  std::vector<float> ages = draw_ages ? rng_.uniform_host(size_t(global_rows)) : std::vector<float>();
  std::vector<Tensor> acc(params.size());
  std::map<std::string, float> values;
  auto t0 = std::chrono::steady_clock::now();
  for (size_t k = 0; k < chunks.size(); ++k) {
    int c = local_[k];
    int row0 = 0;
    for (int j = 0; j < c; ++j) row0 += 2 * chunk_pairs_[size_t(j)];
    float w = chunk_pairs_.empty() ? 1.f : float(chunk_pairs_[size_t(c)]) / float(total_pairs_);
    if (!chunk_pairs_.empty() && chunks[k].batch() != 2 * chunk_pairs_[size_t(c)])
      throw std::invalid_argument("trainer: chunk " + std::to_string(c) + " has " + std::to_string(chunks[k].batch()) +
                                  " maps, expected " + std::to_string(2 * chunk_pairs_[size_t(c)]));
    std::vector<float> a;
    if (draw_ages) a.assign(ages.begin() + row0, ages.begin() + row0 + chunks[k].batch());
    m_.use_random_noise(&noise_rng_[size_t(c)]);
    std::map<std::string, float> v;
    auto g = loss(chunks[k], a, v);
    for (auto& [n, x] : v) values[n] += w * x;
    for (size_t i = 0; i < params.size(); ++i) {
      Tensor gi = w == 1.f ? g[i].detach() : scale(g[i].detach(), w);
      acc[i] = acc[i].defined() ? add(acc[i], gi) : gi;
    }
  }
  if (measure_) {
    Runtime::get().finish();
    compute_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (opt_.comm) {
    // for chunks not computed here the other ranks contribute; losses are summed the same way
    opt_.comm->allreduce_tensors(acc);
    std::vector<float> v;
    for (auto& [n, x] : values) v.push_back(x);
    opt_.comm->allreduce_sum(v);
    size_t i = 0;
    for (auto& [n, x] : values) x = v[i++];
  }
  for (auto& [n, x] : values) r.losses[n] = x;
  check_finite(r.losses, calls_);
  Tensor sq;
  for (size_t i = 0; i < params.size(); ++i) {
    params[i].set_grad(acc[i]);
    Tensor s = sum_all(square(acc[i]));
    sq = sq.defined() ? add(sq, s) : s;
  }
  float g2 = sq.item();
  if (!std::isfinite(g2)) throw NonFiniteError("non-finite gradient (squared norm " + std::to_string(g2) + ")");
  r.grad_sq += g2;
  opt.step();
}

void Trainer::set_chunk_pairs(const std::vector<int>& pairs) {
  if (pairs.size() != chunk_pairs_.size()) throw std::invalid_argument("set_chunk_pairs: the number of chunks is fixed");
  chunk_pairs_ = pairs;
  total_pairs_ = 0;
  for (int p : pairs) total_pairs_ += p;
}

StepReport Trainer::step(const std::vector<TrainBatch>& chunks) {
  StepReport r;
  if (calls_ % 2 == 0) {
    run_chunks(chunks, opt_d_, d_params_, true, [&](const TrainBatch& b, const std::vector<float>& a, auto& v) {
      LossTerms lt = discriminator_losses(m_, b, a);
      v = lt.values();
      return grad({lt.total}, d_params_);
    }, r);
    ++d_steps_;
    if (d_steps_ % opt_.r1_every == 0) {  // lazy R1 after the normal D update (§8.5)
      StepReport r1;
      run_chunks(chunks, opt_d_, d_params_, false, [&](const TrainBatch& b, const std::vector<float>&, auto& v) {
        Tensor p = r1_penalty(m_, b);
        Tensor loss = scale(mean_all(p), opt_.r1_weight);
        auto h = concat({mean_all(p.detach()), loss.detach()}, 0).to_host();
        v["D_R1"] = h[0], v["r1_total"] = h[1];
        return grad({loss}, d_params_);
      }, r1);
      for (auto& [k, x] : r1.losses) r.losses[k] = x;
      r.grad_sq += r1.grad_sq;
      r.r1 = true;
    }
  } else {
    r.generator = true;
    run_chunks(chunks, opt_g_, g_params_, true, [&](const TrainBatch& b, const std::vector<float>& a, auto& v) {
      std::vector<Tensor> g;  // branch by branch: one branch's activations alive at a time
      LossTerms lt = generator_gradients(m_, b, a, g_params_, g);
      v = lt.values();
      return g;
    }, r);
  }
  ++calls_;
  return r;
}

void Trainer::save(const std::string& path, const std::map<std::string, std::string>& meta) const {
  std::map<std::string, std::string> md = meta;
  std::map<std::string, Tensor> state;  // device tensors, downloaded one at a time by save
  md["calls"] = std::to_string(calls_);
  md["d_steps"] = std::to_string(d_steps_);
  md["rng_seed"] = std::to_string(rng_.seed());
  md["rng_offset"] = std::to_string(rng_.offset());
  md["noise_offset"] = std::to_string(noise_rng_[size_t(local_[0])].offset());  // equal for every chunk
  md["freeze_tage"] = opt_.freeze_tage ? "1" : "0";
  for (auto* o : {&opt_g_, &opt_d_}) {
    const char* tag = o == &opt_g_ ? "adam_g" : "adam_d";
    const AdamGroup& g = o->groups()[0];
    md[std::string(tag) + "_step"] = std::to_string(g.step);
    const auto& names = o == &opt_g_ ? g_names_ : d_names_;
    for (size_t i = 0; i < g.m.size(); ++i) {
      state[std::string(tag) + ".m." + names[i]] = g.m[i];
      state[std::string(tag) + ".v." + names[i]] = g.v[i];
    }
  }
  m_.save(path, md, state);
}

std::map<std::string, std::string> Trainer::load(const std::string& path) {
  SafetensorsFile f = read_safetensors(path);
  Model loaded = Model::load(path, f);  // validates every weight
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
  for (auto& n : noise_rng_) n.set_state(n.seed(), std::stoull(need("noise_offset")));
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
