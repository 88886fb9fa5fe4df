#include "semm/losses.h"

#include <algorithm>
#include <functional>
#include <stdexcept>

#include "semm/expressions.h"

namespace semm {

using namespace ops;

std::map<std::string, float> LossTerms::values() const {
  std::map<std::string, float> v;
  std::vector<Tensor> means;
  std::vector<std::string> names;
  for (auto& [n, t] : terms) names.push_back(n), means.push_back(mean_all(t.detach()));
  means.push_back(total.detach());
  names.push_back("total");
  Tensor all = concat(means, 0);
  auto h = all.to_host();
  for (size_t i = 0; i < names.size(); ++i) v[names[i]] = h[i];
  return v;
}

HeadIndex head_index(const SemmConfig& c, const std::vector<float>& label, int rows) {
  HeadIndex h;
  for (int r = 0; r < rows; ++r) {
    const float* l = label.data() + size_t(r) * 30;
    int e = expression_of_weights(l);
    if (e < 0) throw std::invalid_argument("label row " + std::to_string(r) + " is not one of the 20 key expressions");
    h.exp.push_back(e);
    h.age.push_back(nets::age_group(c, l[29]));
  }
  return h;
}

namespace {
Tensor ch(const Tensor& x, int c) { return narrow(x, 1, c, 1); }
Tensor first_half(const Tensor& x) { return narrow(x, 0, 0, x.dim(0) / 2); }

// labels with the age column replaced
std::vector<float> with_ages(const std::vector<float>& label, const std::vector<float>& ages) {
  std::vector<float> l = label;
  for (size_t r = 0; r < ages.size(); ++r) l[r * 30 + 29] = ages[r];
  return l;
}

struct DCall {
  Tensor pe, pa;
  std::vector<Tensor> feats;
};
DCall run_d(const Model& m, const Tensor& x, const std::vector<float>& label, bool feats) {
  auto out = m.discriminate(x, feats);
  HeadIndex h = head_index(m.config(), label, int(x.dim(0)));
  auto [pe, pa] = nets::select_heads(m.config(), out.logits, h.exp, h.age);
  return {pe, pa, out.features};
}

// per-sample softplus(sign * De) + softplus(sign * Da)
Tensor gan(const DCall& d, float sign) { return add(softplus(scale(d.pe, sign)), softplus(scale(d.pa, sign))); }

// (1/7) sum_l mean |f_l(a) - f_l(b)|, b's features carry no gradient
Tensor feature_matching(const std::vector<Tensor>& fa, const std::vector<Tensor>& fb) {
  Tensor s;
  for (size_t l = 0; l < fa.size(); ++l) {
    Tensor t = l1_loss(fa[l], fb[l].detach());
    s = s.defined() ? add(s, t) : t;
  }
  return scale(s, 1.f / float(fa.size()));
}

// feature_matching for row groups of one D call against targets with the same row order: term g
// is (1/7) sum_l mean |f_l(a) - f_l(b)| over rows [r0, r0 + n) of group g (no copies of the
// feature maps: per-row sums, then the groups' slices of those).
std::vector<Tensor> feature_matching_groups(const std::vector<Tensor>& fa, const std::vector<Tensor>& fb,
                                            const std::vector<std::pair<int, int>>& groups) {
  std::vector<Tensor> s(groups.size());
  for (size_t l = 0; l < fa.size(); ++l) {
    Tensor per_row = sum(abs(sub(fa[l], fb[l].detach())), {1, 2, 3});
    const double row_numel = double(fa[l].numel() / fa[l].dim(0));
    for (size_t g = 0; g < groups.size(); ++g) {
      auto [r0, n] = groups[g];
      Tensor t = scale(sum_all(narrow(per_row, 0, r0, n)), float(1.0 / (row_numel * n)));
      s[g] = s[g].defined() ? add(s[g], t) : t;
    }
  }
  for (Tensor& t : s) t = scale(t, 1.f / float(fa.size()));
  return s;
}

// rows [r0, r0 + n) of each tensor
std::vector<Tensor> rows_of(const std::vector<Tensor>& ts, int r0, int n) {
  std::vector<Tensor> out;
  for (const Tensor& t : ts) out.push_back(narrow(t, 0, r0, n));
  return out;
}

// Rows per batched network call: one call over more rows is faster (larger kernels) but its
// backward temporaries grow with them; D-step calls over all 9B/2 rows at once ran the paper
// config's 8-pair step out of host memory (24 GB), and a merged rec + mix G branch of 3B/2 rows
// is kept to small batches.
constexpr int kBatchedRows = 24;
constexpr int kMergedRows = 12;

Tensor decode_rows(const Model& m, const Latent& z) {
  const int R = int(z.sp.dim(0));
  if (R <= kBatchedRows) return m.decode(z);
  std::vector<Tensor> parts;
  for (int r0 = 0; r0 < R; r0 += kBatchedRows) {
    const int n = std::min(kBatchedRows, R - r0);
    parts.push_back(m.decode({narrow(z.sp, 0, r0, n), narrow(z.gl, 0, r0, n)}));
  }
  return concat(parts, 0);
}
Latent encode_rows(const Model& m, const Tensor& x) {
  const int R = int(x.dim(0));
  if (R <= kBatchedRows) return m.encode(x);
  std::vector<Tensor> sp, gl;
  for (int r0 = 0; r0 < R; r0 += kBatchedRows) {
    Latent z = m.encode(narrow(x, 0, r0, std::min(kBatchedRows, R - r0)));
    sp.push_back(z.sp), gl.push_back(z.gl);
  }
  return {concat(sp, 0), concat(gl, 0)};
}
// D logits of every row (no features), in calls of at most kBatchedRows rows
DCall run_d_rows(const Model& m, const Tensor& x, const std::vector<float>& label) {
  const int R = int(x.dim(0));
  if (R <= kBatchedRows) return run_d(m, x, label, false);
  std::vector<Tensor> pe, pa;
  for (int r0 = 0; r0 < R; r0 += kBatchedRows) {
    const int n = std::min(kBatchedRows, R - r0);
    std::vector<float> l(label.begin() + size_t(r0) * 30, label.begin() + size_t(r0 + n) * 30);
    DCall d = run_d(m, narrow(x, 0, r0, n), l, false);
    pe.push_back(d.pe), pa.push_back(d.pa);
  }
  return {concat(pe, 0), concat(pa, 0), {}};
}

Tensor ages_tensor(const std::vector<float>& a) { return Tensor::from_host(a, {int64_t(a.size()), 1}); }
Tensor exp_tensor(const std::vector<float>& label, int rows) {
  std::vector<float> e;
  for (int r = 0; r < rows; ++r) e.insert(e.end(), label.begin() + r * 30, label.begin() + r * 30 + 29);
  return Tensor::from_host(e, {rows, 29});
}

void finish(LossTerms& lt) {
  for (auto& [n, t] : lt.terms) lt.total = lt.total.defined() ? add(lt.total, mean_all(t)) : mean_all(t);
}
}  // namespace

namespace {
using Terms = std::map<std::string, Tensor>;

// The generator objective as independent branches, each ending in its own loss terms: rec; mix;
// mix_age + cyc (cyc re-encodes mix_age); mix_seg. z is E(X) (or leaves standing for it); after
// each branch `done` receives that branch's terms. The decoder calls (and so the noise draws)
// keep the order rec, mix, mix_age, cyc, mix_seg.
// With `cut` set (branch by branch), mix_age is also cut from cyc: cut(cyc's terms, leaf) returns
// their gradient at the leaf standing for mix_age, and done(mix_age's terms, {mix_age}, {that
// gradient}) sends both back through mix_age's graph. Without it, done(terms, {}, {}) for all.
using Done = std::function<void(Terms&, const std::vector<Tensor>&, const std::vector<Tensor>&)>;
using Cut = std::function<Tensor(Terms&, const Tensor& leaf)>;
void generator_branches(const Model& m, const TrainBatch& b, const std::vector<float>& random_age, const Latent& z,
                        const Done& done, const Cut& cut = nullptr) {
  const int B = b.batch();
  if (B % 2 || int(random_age.size()) != B) throw std::invalid_argument("generator_losses: even batch and B ages");
  const Tensor& X = b.real;
  const Tensor& Y = b.real_swap;
  std::vector<float> L = b.label, L_half(L.begin(), L.begin() + (B / 2) * 30);
  std::vector<float> own_age;
  for (int r = 0; r < B; ++r) own_age.push_back(L[size_t(r) * 30 + 29]);
  DCall d_real, d_real_half;
  {
    NoGrad ng;  // real features are targets; both sets from one D call (rows: X's first half | Y)
    std::vector<float> l2 = L_half;
    l2.insert(l2.end(), L.begin(), L.end());
    d_real = run_d(m, concat({first_half(X), Y}, 0), l2, true);
    d_real_half.feats = rows_of(d_real.feats, 0, B / 2);
  }
  const Tensor Xh = first_half(X);
  // rec and mix: one decoder call and one D call for both (rows: rec B/2 | mix B) when that is
  // at most kMergedRows rows, else one branch each (larger merged calls raise the peak memory)
  auto rec_mix = [&](bool with_rec, bool with_mix) {
    Terms t;
    std::vector<Tensor> sp, gl;
    std::vector<float> l2;
    if (with_rec) sp.push_back(first_half(z.sp)), gl.push_back(first_half(z.gl)), l2 = L_half;
    if (with_mix) {
      Latent zm = m.transform_expression({swap_pairs(z.sp), swap_pairs(z.gl)}, exp_tensor(L, B));
      sp.push_back(zm.sp), gl.push_back(zm.gl);
      l2.insert(l2.end(), L.begin(), L.end());
    }
    Tensor out = m.decode({concat(sp, 0), concat(gl, 0)});
    DCall d = run_d(m, out, l2, true);
    auto part = [&](int r0, int n) { return DCall{narrow(d.pe, 0, r0, n), narrow(d.pa, 0, r0, n), {}}; };
    // the fakes' rows line up with the real targets' (X's first half | Y)
    std::vector<Tensor> fm;
    if (with_rec && with_mix) fm = feature_matching_groups(d.feats, d_real.feats, {{0, B / 2}, {B / 2, B}});
    else if (with_rec) fm = feature_matching_groups(d.feats, d_real_half.feats, {{0, B / 2}});
    else fm = feature_matching_groups(d.feats, rows_of(d_real.feats, B / 2, B), {{0, B}});
    int r0 = 0;
    if (with_rec) {
      Tensor rec = narrow(out, 0, 0, B / 2);
      t["G_L1"] = l1_loss(ch(rec, 0), ch(Xh, 0));
      t["G_L1_dpmap"] = l1_loss(ch(rec, 1), ch(Xh, 1));
      t["G_GAN_rec"] = scale(gan(part(0, B / 2), -1.f), 0.25f);
      t["G_FM"] = scale(fm[0], 20.f);
      r0 = B / 2;
    }
    if (with_mix) {
      Tensor mix = narrow(out, 0, r0, B);
      t["G_L1_mix"] = l1_loss(ch(mix, 0), ch(Y, 0));
      t["G_GAN_mix"] = scale(gan(part(r0, B), -1.f), 0.5f);
      t["G_FM_mix"] = scale(fm.back(), 20.f);
    }
    done(t, {}, {});
  };
  if (B / 2 + B <= kMergedRows) {
    rec_mix(true, true);
  } else {
    rec_mix(true, false);
    rec_mix(false, true);
  }
  {
    Tensor mix_age = m.decode(m.transform_age(z, ages_tensor(random_age)));
    Tensor ma = cut ? mix_age.detach().set_requires_grad() : mix_age;
    Terms tc;
    Tensor cyc = m.decode(m.transform_age(m.encode(ma), ages_tensor(own_age)));
    DCall d_cyc = run_d(m, first_half(cyc), L_half, true);
    tc["G_L1_cyc"] = l1_loss(ch(cyc, 0), ch(X, 0));
    tc["G_L1_cyc_dpmap"] = l1_loss(ch(cyc, 1), ch(X, 1));
    tc["G_FM_mix_age"] = scale(feature_matching(d_cyc.feats, d_real_half.feats), 20.f);
    Tensor g_ma = cut ? cut(tc, ma) : Tensor();
    if (!cut) done(tc, {}, {});
    Terms ta;
    DCall d_mix_age = run_d(m, mix_age, with_ages(L, random_age), false);
    ta["G_GAN_mix_age"] = scale(gan(d_mix_age, -1.f), 0.5f);
    if (cut) done(ta, {mix_age}, {g_ma});
    else done(ta, {}, {});
  }
  {
    Terms t;
    Tensor X_mix = concat({ch(X, 0), swap_pairs(ch(X, 1))}, 1);
    Tensor mix_seg = m.decode(m.encode(X_mix));
    DCall d_mix_seg = run_d(m, mix_seg, L, false);
    t["G_L1_seg"] = scale(l1_loss(ch(mix_seg, 0), ch(X_mix, 0)), 50.f);
    t["G_GAN_mix_seg"] = scale(gan(d_mix_seg, -1.f), 0.5f);
    done(t, {}, {});
  }
}

Tensor sum_of_means(const Terms& t) {
  Tensor s;
  for (auto& [n, x] : t) s = s.defined() ? add(s, mean_all(x)) : mean_all(x);
  return s;
}
}  // namespace

LossTerms generator_losses(const Model& m, const TrainBatch& b, const std::vector<float>& random_age) {
  LossTerms lt;
  generator_branches(m, b, random_age, m.encode(b.real), [&](Terms& t, const std::vector<Tensor>&, const std::vector<Tensor>&) {
    for (auto& [n, x] : t) lt.terms[n] = x;
  });
  finish(lt);
  return lt;
}

LossTerms generator_gradients(const Model& m, const TrainBatch& b, const std::vector<float>& random_age,
                              const std::vector<Tensor>& params, std::vector<Tensor>& grads) {
  Latent z = m.encode(b.real);
  Latent zl{z.sp.detach().set_requires_grad(), z.gl.detach().set_requires_grad()};
  std::vector<Tensor> inputs = params;
  inputs.push_back(zl.sp), inputs.push_back(zl.gl);
  std::vector<Tensor> acc(inputs.size());
  auto add_into = [](std::vector<Tensor>& into, const std::vector<Tensor>& g) {
    for (size_t i = 0; i < g.size(); ++i) into[i] = into[i].defined() ? add(into[i], g[i].detach()) : g[i].detach();
  };
  LossTerms lt;
  auto keep = [&](const Terms& t) {
    for (auto& [n, x] : t) lt.terms[n] = x.detach();
  };
  Done done = [&](Terms& t, const std::vector<Tensor>& outs, const std::vector<Tensor>& gouts) {
    std::vector<Tensor> o = {sum_of_means(t)}, go = {Tensor::full({1}, 1.f)};
    o.insert(o.end(), outs.begin(), outs.end());
    go.insert(go.end(), gouts.begin(), gouts.end());
    add_into(acc, grad(o, inputs, go));  // this (part of a) branch's graph is released after this
    keep(t);
  };
  Cut cut = [&](Terms& t, const Tensor& leaf) {
    std::vector<Tensor> in = inputs;
    in.push_back(leaf);
    std::vector<Tensor> g = grad({sum_of_means(t)}, in);
    Tensor at_leaf = g.back().detach();
    g.pop_back();
    add_into(acc, g);
    keep(t);
    return at_leaf;
  };
  generator_branches(m, b, random_age, zl, done, cut);
  // E's share: the accumulated gradients at its outputs, back through the kept encoder graph
  const size_t P = params.size();
  std::vector<Tensor> ge = grad({z.sp, z.gl}, params, {acc[P], acc[P + 1]});
  acc.resize(P);
  add_into(acc, ge);
  grads = acc;
  finish(lt);
  return lt;
}

LossTerms discriminator_losses(const Model& m, const TrainBatch& b, const std::vector<float>& random_age) {
  const int B = b.batch();
  if (B % 2 || int(random_age.size()) != B) throw std::invalid_argument("discriminator_losses: even batch and B ages");
  const Tensor& X = b.real;
  std::vector<float> L = b.label, L_half(L.begin(), L.begin() + (B / 2) * 30);
  // The fakes in one decoder call and every D evaluation in one discriminator call, split into
  // calls of at most kBatchedRows rows (the networks act per sample: the same values as separate
  // calls, in fewer and larger kernels).
  // Rows: real X (B) | rec (B/2) | mix (B) | mix_age (B) | mix_seg (B).
  Tensor fakes;
  {
    NoGrad ng;  // fakes from frozen E / G / T
    Latent both = encode_rows(m, concat({X, concat({ch(X, 0), swap_pairs(ch(X, 1))}, 1)}, 0));
    Latent z{narrow(both.sp, 0, 0, B), narrow(both.gl, 0, 0, B)};
    Latent zs{narrow(both.sp, 0, B, B), narrow(both.gl, 0, B, B)};
    Latent mix = m.transform_expression({swap_pairs(z.sp), swap_pairs(z.gl)}, exp_tensor(L, B));
    Latent mix_age = m.transform_age(z, ages_tensor(random_age));
    fakes = decode_rows(m, {concat({first_half(z.sp), mix.sp, mix_age.sp, zs.sp}, 0),
                            concat({first_half(z.gl), mix.gl, mix_age.gl, zs.gl}, 0)});
  }
  std::vector<float> all_labels = L;
  for (const auto& part : {L_half, L, with_ages(L, random_age), L}) all_labels.insert(all_labels.end(), part.begin(), part.end());
  DCall d = run_d_rows(m, concat({X, fakes}, 0), all_labels);
  int row = 0;
  auto rows = [&](int n) {
    DCall s{narrow(d.pe, 0, row, n), narrow(d.pa, 0, row, n), {}};
    row += n;
    return s;
  };
  LossTerms lt;
  lt.terms["D_real"] = gan(rows(B), -1.f);
  lt.terms["D_rec"] = scale(gan(rows(B / 2), 1.f), 0.25f);
  lt.terms["D_mix"] = scale(gan(rows(B), 1.f), 0.25f);
  lt.terms["D_mix_age"] = scale(gan(rows(B), 1.f), 0.25f);
  lt.terms["D_mix_seg"] = scale(gan(rows(B), 1.f), 0.25f);
  finish(lt);
  return lt;
}

Tensor r1_penalty(const Model& m, const TrainBatch& b) {
  Tensor x = b.real.detach().clone().set_requires_grad(true);
  DCall d = run_d(m, x, b.label, false);
  Tensor s = scale(add(sum_all(d.pe), sum_all(d.pa)), 0.5f);
  Tensor g = grad({s}, {x}, {}, true)[0];
  Tensor sq = sum(square(g), {1, 2, 3});  // per sample
  return scale(sq, 5.f);
}

}  // namespace semm
