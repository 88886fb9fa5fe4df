// The SEMM training objective (spec §8): the generator step's losses, the discriminator step's
// losses and the lazy R1 penalty, built on the tape from one batch.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "semm/model.h"

namespace semm {

// One minibatch as §8.1 assembles it: B = 2P maps, rows 2p / 2p+1 are the pair (A_p, B_p).
struct TrainBatch {
  Tensor real;       // (B, 2, 256, 256) interleave(A, B)
  Tensor real_swap;  // (B, 2, 256, 256) interleave(B identity with A expression, A identity with B expression)
  std::vector<float> label;  // (B, 30): 29 expression weights + normalised age (host copy)
  int batch() const { return int(real.dim(0)); }
};

struct LossTerms {
  std::map<std::string, Tensor> terms;  // each as returned by the original (per-sample or scalar)
  Tensor total;                         // sum of the terms' means
  std::map<std::string, float> values() const;  // means, read back (one sync)
};

// Discriminator heads for a batch of labels (B, 30) on the host: expression row lookup and age group.
struct HeadIndex {
  std::vector<int> exp, age;
};
HeadIndex head_index(const SemmConfig& c, const std::vector<float>& label, int rows);

// Generator step graph (E, G, TExp, TAge trainable; D frozen but differentiated through).
// random_age: the U(0,1) target ages (B values) drawn for this step.
LossTerms generator_losses(const Model& m, const TrainBatch& b, const std::vector<float>& random_age);
// The same step's gradients w.r.t. params (any subset of E, G, TExp, TAge), computed branch by
// branch (rec; mix; mix_age + cyc; mix_seg) so that only one branch's graph is alive at a time:
// the branches' gradients at E(X) are accumulated and sent back through E once. Returns the
// terms (detached) and fills grads (one per param); mathematically equal to
// grad(generator_losses(...).total, params).
LossTerms generator_gradients(const Model& m, const TrainBatch& b, const std::vector<float>& random_age,
                              const std::vector<Tensor>& params, std::vector<Tensor>& grads);
// Discriminator step graph on detached fakes.
LossTerms discriminator_losses(const Model& m, const TrainBatch& b, const std::vector<float>& random_age);
// Lazy R1: per-sample 5 * ||d(0.5 * sum(De + Da)) / dx||^2 (B values), through double backward.
Tensor r1_penalty(const Model& m, const TrainBatch& b);

}  // namespace semm
