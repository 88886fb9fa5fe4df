#include "semm/config.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace semm {

SemmConfig SemmConfig::paper() { return SemmConfig(); }

SemmConfig SemmConfig::small() {
  SemmConfig c;
  c.name = "small";
  c.netE_scale_capacity = 0.0625, c.netE_nc_max = 32;
  c.netG_scale_capacity = 0.0625;
  c.netD_scale_capacity = 0.015625, c.netD_cap_4x4_8x8 = 16;
  c.global_code_ch = 16;
  c.netTExp_feature_dim = 32, c.netTAge_feature_dim = 32;
  return c;
}

SemmConfig SemmConfig::tiny() {
  SemmConfig c;
  c.name = "tiny";
  c.netE_scale_capacity = 0.0625, c.netE_nc_max = 64;
  c.netG_scale_capacity = 0.0625;
  c.netD_scale_capacity = 0.03125, c.netD_cap_4x4_8x8 = 64;
  c.global_code_ch = 32;
  c.netTExp_feature_dim = 128, c.netTAge_feature_dim = 128;
  return c;
}

SemmConfig SemmConfig::by_name(const std::string& n) {
  if (n == "paper") return paper();
  if (n == "small") return small();
  if (n == "tiny") return tiny();
  throw std::invalid_argument("unknown configuration '" + n + "' (paper, small, tiny)");
}

static int py_round(double x) { return int(std::nearbyint(x)); }  // banker's rounding, as Python's round

int SemmConfig::e_nc(int i) const { return std::min(netE_nc_max, py_round(std::pow(2.0, 5 + i) * netE_scale_capacity)); }
int SemmConfig::g_nf(int j) const { return int(std::min(512.0, 128.0 * std::pow(2.0, 5 - j)) * netG_scale_capacity); }
int SemmConfig::g_head_nc(int i) const { return std::max(8, py_round((i + 1) / 2.0 * g_nf(0))); }
int SemmConfig::d_channels(int res) const {
  double cm = 2.0 * netD_scale_capacity;
  if (res <= 8) return netD_cap_4x4_8x8;
  int base = res == 16 || res == 32 ? 512 : res == 64 ? 256 : res == 128 ? 128 : 64;
  return std::min(512, int(base * cm));
}

std::map<std::string, std::string> SemmConfig::to_metadata() const {
  auto d = [](double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  };
  return {{"config", name},
          {"input_nc", std::to_string(input_nc)},
          {"crop_size", std::to_string(crop_size)},
          {"spatial_code_ch", std::to_string(spatial_code_ch)},
          {"global_code_ch", std::to_string(global_code_ch)},
          {"netE_scale_capacity", d(netE_scale_capacity)},
          {"netE_nc_max", std::to_string(netE_nc_max)},
          {"netE_num_downsampling_sp", std::to_string(netE_num_downsampling_sp)},
          {"netE_num_downsampling_gl", std::to_string(netE_num_downsampling_gl)},
          {"netG_scale_capacity", d(netG_scale_capacity)},
          {"netG_num_base_resnet_layers", std::to_string(netG_num_base_resnet_layers)},
          {"netD_scale_capacity", d(netD_scale_capacity)},
          {"netD_cap_4x4_8x8", std::to_string(netD_cap_4x4_8x8)},
          {"netTExp_feature_dim", std::to_string(netTExp_feature_dim)},
          {"netTAge_feature_dim", std::to_string(netTAge_feature_dim)},
          {"t_num_layers", std::to_string(t_num_layers)}};
}

SemmConfig SemmConfig::from_metadata(const std::map<std::string, std::string>& m) {
  SemmConfig c;
  auto get = [&](const char* k) -> const std::string& {
    auto it = m.find(k);
    if (it == m.end()) throw std::runtime_error(std::string("checkpoint metadata lacks '") + k + "'");
    return it->second;
  };
  c.name = get("config");
  c.input_nc = std::stoi(get("input_nc"));
  c.crop_size = std::stoi(get("crop_size"));
  c.spatial_code_ch = std::stoi(get("spatial_code_ch"));
  c.global_code_ch = std::stoi(get("global_code_ch"));
  c.netE_scale_capacity = std::stod(get("netE_scale_capacity"));
  c.netE_nc_max = std::stoi(get("netE_nc_max"));
  c.netE_num_downsampling_sp = std::stoi(get("netE_num_downsampling_sp"));
  c.netE_num_downsampling_gl = std::stoi(get("netE_num_downsampling_gl"));
  c.netG_scale_capacity = std::stod(get("netG_scale_capacity"));
  c.netG_num_base_resnet_layers = std::stoi(get("netG_num_base_resnet_layers"));
  c.netD_scale_capacity = std::stod(get("netD_scale_capacity"));
  c.netD_cap_4x4_8x8 = std::stoi(get("netD_cap_4x4_8x8"));
  c.netTExp_feature_dim = std::stoi(get("netTExp_feature_dim"));
  c.netTAge_feature_dim = std::stoi(get("netTAge_feature_dim"));
  c.t_num_layers = std::stoi(get("t_num_layers"));
  return c;
}

namespace {
struct Builder {
  std::vector<ParamSpec> out;
  void add(const std::string& n, Shape s, Init i = Init::Normal, Shape torch = {}) {
    out.push_back({n, s, torch.empty() ? s : torch, i});
  }
  // ConvLayer: Conv.weight (+ Conv.bias when bias and not activate) (+ Act.bias when activate and bias)
  void conv_layer(const std::string& p, int in, int outc, int k, bool bias = true, bool activate = true) {
    add(p + ".Conv.weight", {outc, in, k, k});
    if (bias && !activate) add(p + ".Conv.bias", {outc}, Init::Zeros);
    if (activate && bias) add(p + ".Act.bias", {outc}, Init::Zeros);
  }
  void resblock(const std::string& p, int in, int outc) {
    conv_layer(p + ".conv1", in, in, 3);
    conv_layer(p + ".conv2", in, outc, 3);
    conv_layer(p + ".skip", in, outc, 1, false, false);
  }
  void linear(const std::string& p, int in, int outc, Init w = Init::Normal, Init b = Init::Zeros) {
    add(p + ".weight", {outc, in}, w);
    add(p + ".bias", {outc}, b);
  }
  void modconv(const std::string& p, int in, int outc, int k, int style) {
    add(p + ".weight", {outc, in, k, k}, Init::Normal, {1, outc, in, k, k});
    linear(p + ".modulation", style, in, Init::Normal, Init::Ones);
  }
  void styled_conv(const std::string& p, int in, int outc, int style) {
    modconv(p + ".conv", in, outc, 3, style);
    add(p + ".noise.weight", {1}, Init::Zeros);
    add(p + ".activate.bias", {outc}, Init::Zeros);
  }
  void mapping(const std::string& p, int in, int cond, int feat, int outd, int layers) {
    for (int l = 0; l < layers; ++l)
      linear(p + ".layers." + std::to_string(l), (l == 0 ? in : feat) + cond, l == layers - 1 ? outd : feat,
             Init::NormalLrMul, Init::Zeros);
  }
};
}  // namespace

std::vector<ParamSpec> param_specs(const SemmConfig& c) {
  Builder b;
  // E (spec §3)
  b.conv_layer("E.FromRGB", c.input_nc, c.e_nc(0), 1);
  for (int i = 0; i < c.netE_num_downsampling_sp; ++i)
    b.resblock("E.DownToSpatialCode.ResBlockDownBy" + std::to_string(1 << i), c.e_nc(i), c.e_nc(i + 1));
  int mid = c.e_nc(c.netE_num_downsampling_sp);
  b.conv_layer("E.ToSpatialCode.0", mid, mid, 1);
  b.conv_layer("E.ToSpatialCode.1", mid, c.spatial_code_ch, 1, true, false);
  for (int i = 0; i < c.netE_num_downsampling_gl; ++i) {
    int a = c.netE_num_downsampling_sp + i;
    b.conv_layer("E.DownToGlobalCode.ConvLayerDownBy" + std::to_string(1 << a), c.e_nc(a), c.e_nc(a + 1), 3);
  }
  b.linear("E.ToGlobalCode.0", c.e_nc(c.netE_num_downsampling_sp + c.netE_num_downsampling_gl), c.global_code_ch);
  // G (spec §4)
  const int gc = c.global_code_ch;
  b.linear("G.SpatialCodeModulation.scale", gc, c.spatial_code_ch);
  b.linear("G.SpatialCodeModulation.bias", gc, c.spatial_code_ch);
  int in = c.spatial_code_ch;
  for (int i = 0; i < c.netG_num_base_resnet_layers; ++i) {
    int o = c.g_head_nc(i);
    std::string p = "G.HeadResnetBlock" + std::to_string(i);
    b.styled_conv(p + ".conv1", in, o, gc);
    b.styled_conv(p + ".conv2", o, o, gc);
    if (in != o) b.conv_layer(p + ".skip", in, o, 1, false, false);
    in = o;
  }
  for (int j = 1, res = c.sp_res() * 2; res <= c.crop_size; ++j, res *= 2) {
    int o = c.g_nf(j);
    std::string p = "G.UpsamplingResBlock" + std::to_string(res);
    b.styled_conv(p + ".conv1", in, o, gc);
    b.styled_conv(p + ".conv2", o, o, gc);
    if (in != o) b.conv_layer(p + ".skip", in, o, 1);
    in = o;
  }
  b.add("G.ToRGB.bias", {1, c.input_nc, 1, 1}, Init::Zeros);
  b.modconv("G.ToRGB.conv", in, c.input_nc, 1, gc);
  // D (spec §5)
  b.conv_layer("D.stylegan2_D.convs.0", c.input_nc, c.d_channels(c.crop_size), 1);
  int di = 1;
  for (int res = c.crop_size; res > 4; res /= 2, ++di)
    b.resblock("D.stylegan2_D.convs." + std::to_string(di), c.d_channels(res), c.d_channels(res / 2));
  int c4 = c.d_channels(4);
  b.conv_layer("D.stylegan2_D.final_conv", c4, c4, 3);
  b.linear("D.stylegan2_D.final_linear.0", c4 * 16, c4);
  b.linear("D.stylegan2_D.final_linear.1", c4, c.n_exp + c.n_age);
  // T modules (spec §6)
  b.mapping("TExp.mapping", c.embed_dim(), c.exp_cond_dim, c.netTExp_feature_dim, c.embed_dim(), c.t_num_layers);
  b.mapping("TAge.mapping", c.embed_dim(), 1, c.netTAge_feature_dim, c.embed_dim(), c.t_num_layers);
  b.mapping("TAge.mapping_global", gc, 1, c.netTAge_feature_dim, gc, c.t_num_layers);
  return b.out;
}

int64_t param_count(const SemmConfig& c, const std::string& net) {
  int64_t n = 0;
  for (auto& s : param_specs(c))
    if (s.name.compare(0, net.size() + 1, net + ".") == 0) n += numel_of(s.shape);
  return n;
}

}  // namespace semm
