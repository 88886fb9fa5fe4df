// Network capacities. One code path builds every configuration: the paper's, the golden
// fixtures' "small", and a "tiny" one for fast CPU training.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "host/tensor.h"

namespace semm {

struct SemmConfig {
  std::string name = "paper";
  int input_nc = 2, crop_size = 256;
  int spatial_code_ch = 8, global_code_ch = 64;
  double netE_scale_capacity = 0.25;
  int netE_nc_max = 512, netE_num_downsampling_sp = 5, netE_num_downsampling_gl = 2;
  double netG_scale_capacity = 0.25;
  int netG_num_base_resnet_layers = 2;
  double netD_scale_capacity = 0.25;
  int netD_cap_4x4_8x8 = 512;  // the original hard-codes 512 there; the small fixtures cap it
  int netTExp_feature_dim = 512, netTAge_feature_dim = 512, t_num_layers = 4;
  float t_lr_mul = 0.01f;
  int exp_cond_dim = 29, n_exp = 20, n_age = 7;

  static SemmConfig paper();
  static SemmConfig small();  // ../shared/golden/small
  static SemmConfig tiny();   // ours: fast CPU training
  static SemmConfig by_name(const std::string& name);  // throws on an unknown name

  // derived channel rules (spec §3-§5)
  int e_nc(int i) const;
  int g_nf(int j) const;
  int g_head_nc(int i) const;
  int d_channels(int res) const;
  int sp_res() const { return crop_size >> netE_num_downsampling_sp; }
  int embed_dim() const { return spatial_code_ch * sp_res() * sp_res(); }

  std::map<std::string, std::string> to_metadata() const;
  static SemmConfig from_metadata(const std::map<std::string, std::string>& m);
};

enum class Init { Normal, NormalLrMul, Zeros, Ones };

struct ParamSpec {
  std::string name;   // the original state-dict key
  Shape shape;        // ours (rank <= 4)
  Shape torch_shape;  // the original's (modulated-conv weights are (1, out, in, k, k))
  Init init = Init::Normal;
};

// Every trainable parameter of E, G, D, TExp and TAge for a configuration, in state-dict order.
std::vector<ParamSpec> param_specs(const SemmConfig& c);
// Parameter count of one network ("E", "G", "D", "TExp", "TAge").
int64_t param_count(const SemmConfig& c, const std::string& net);

}  // namespace semm
