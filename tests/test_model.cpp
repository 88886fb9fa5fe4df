// semm::Model: checkpoints (round trip, every corruption reported), the editing API against the
// golden fixtures, noise handling, and the .pth converter.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <unistd.h>

#include "semm/expressions.h"
#include "semm/fixture.h"
#include "semm/model.h"
#include "test_util.h"

using namespace semm;
namespace fs = std::filesystem;

namespace {
std::string tmpdir(const std::string& name) {
  fs::path p = fs::path(SEMM_BINARY_DIR) / "test_tmp" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}
double max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  REQUIRE(a.size() == b.size());
  double e = 0;
  for (size_t i = 0; i < a.size(); ++i) e = std::max(e, double(std::fabs(a[i] - b[i])));
  return e;
}
double max_abs(const std::vector<float>& a) {
  double m = 0;
  for (float x : a) m = std::max(m, double(std::fabs(x)));
  return m;
}
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("checkpoint round trip is exact and every corruption is a clear error") {
  std::string d = tmpdir("ckpt");
  Model m(SemmConfig::small(), 5);
  m.save(d + "/a.safetensors");
  Model r = Model::load(d + "/a.safetensors");
  CHECK(r.config().to_metadata() == m.config().to_metadata());
  for (auto& [n, t] : m.params()) CHECK_MESSAGE(t.to_host() == r.params().at(n).to_host(), n);
  CHECK(!fs::exists(d + "/a.safetensors.tmp-" + std::to_string(::getpid())));

  SafetensorsFile f = read_safetensors(d + "/a.safetensors");
  // wrong shape, missing and unexpected tensors: all reported at once
  SafetensorsFile bad = f;
  bad.tensors["G.ToRGB.bias"].shape = {2, 1, 1, 1};
  bad.tensors.erase("E.FromRGB.Act.bias");
  bad.tensors["E.Bogus.weight"] = {{1}, {0.f}};
  write_safetensors(d + "/bad.safetensors", bad);
  std::string e = error_of([&] { Model::load(d + "/bad.safetensors"); });
  CHECK(e.find(d + "/bad.safetensors") != std::string::npos);
  CHECK(e.find("G.ToRGB.bias") != std::string::npos);
  CHECK(e.find("missing tensor 'E.FromRGB.Act.bias'") != std::string::npos);
  CHECK(e.find("unexpected tensor 'E.Bogus.weight'") != std::string::npos);
  // truncated file
  std::string bytes;
  {
    std::ifstream in(d + "/a.safetensors", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  {
    std::ofstream o(d + "/trunc.safetensors", std::ios::binary);
    o.write(bytes.data(), std::streamsize(bytes.size() - 100));
  }
  e = error_of([&] { Model::load(d + "/trunc.safetensors"); });
  CHECK(e.find("trunc.safetensors") != std::string::npos);
  CHECK(e.find("past the end") != std::string::npos);
  // corrupt header
  std::string hdr = bytes;
  hdr[8] = 'x';  // the JSON no longer parses
  {
    std::ofstream o(d + "/hdr.safetensors", std::ios::binary);
    o.write(hdr.data(), std::streamsize(hdr.size()));
  }
  CHECK(error_of([&] { Model::load(d + "/hdr.safetensors"); }).find("corrupt safetensors header") != std::string::npos);
  CHECK(error_of([&] { Model::load(d + "/missing.safetensors"); }).find("missing.safetensors: cannot open") != std::string::npos);
  // a checkpoint without configuration metadata
  SafetensorsFile nometa = f;
  nometa.metadata.clear();
  write_safetensors(d + "/nometa.safetensors", nometa);
  CHECK(error_of([&] { Model::load(d + "/nometa.safetensors"); }).find("metadata lacks") != std::string::npos);
}

TEST_CASE("a streamed safetensors write fetches each tensor once, in order, and leaves nothing on a bad one") {
  const std::string d = tmpdir("stream");
  std::vector<std::string> order;
  auto src = [&](const std::string& name, Shape shape, size_t n) {
    return TensorSource{shape, nullptr, [&order, name, n] {
                          order.push_back(name);
                          std::vector<float> v(n);
                          for (size_t i = 0; i < n; ++i) v[i] = float(i) + 0.5f * float(name.size());
                          return v;
                        }};
  };
  std::map<std::string, TensorSource> t{{"b", src("b", {3, 17}, 51)}, {"a", src("a", {1}, 1)}, {"c", src("cc", {65}, 65)}};
  write_safetensors_streamed(d + "/ok.safetensors", {{"k", "v"}}, t);
  CHECK(order == std::vector<std::string>{"a", "b", "cc"});  // file order = name order, once each
  SafetensorsFile f = read_safetensors(d + "/ok.safetensors");
  CHECK(f.metadata.at("k") == "v");
  REQUIRE(f.tensors.size() == 3);
  CHECK(f.tensors.at("b").shape == Shape{3, 17});
  CHECK(f.tensors.at("b").data[50] == 50.5f);
  CHECK(f.tensors.at("c").data[64] == 65.f);
  // a source that returns the wrong number of values: an error naming it, and no file (nor temp file)
  t["b"] = src("b", {3, 17}, 50);
  const std::string e = error_of([&] { write_safetensors_streamed(d + "/bad.safetensors", {}, t); });
  CHECK(e.find("tensor 'b' has 50 values") != std::string::npos);
  size_t files = 0;
  for (auto& x : fs::directory_iterator(d)) files += x.path().filename() != "ok.safetensors";
  CHECK(files == 0);
}

TEST_CASE("the editing API reproduces the original's reconstruction and edits") {
  SEMM_REQUIRE_SHARED("model API parity");
  std::string dir = semm::test::shared_dir() + "/golden/small";
  Fixture fx(dir);
  Model m = Model::from_fixture(dir, SemmConfig::small());
  NoGrad ng;
  auto real = fx.host("batch/real");
  Latent z = m.encode_host(real, 4);
  auto rec = m.decode_host(z), want = fx.host("forward/recon");
  CHECK(max_abs_diff(rec, want) <= 1e-4 * max_abs(want) + 1e-5);
  Latent z0{ops::narrow(z.sp, 0, 0, 1), ops::narrow(z.gl, 0, 0, 1)};
  const char* names[3] = {"2_smile", "19_brow_raiser", "5_jaw_left"};
  auto exp_out = fx.host("forward/exp_edit/out");
  size_t per = exp_out.size() / 3;
  for (int i = 0; i < 3; ++i) {
    auto out = m.decode(m.transform_expression(z0, names[i])).to_host();
    std::vector<float> w(exp_out.begin() + long(per) * i, exp_out.begin() + long(per) * (i + 1));
    CHECK_MESSAGE(max_abs_diff(out, w) <= 1e-4 * max_abs(w) + 1e-5, names[i]);
  }
  // 51 FaceScape weights map onto the same 29-d condition
  auto a = m.transform_expression(z0, expression_weights51(1)).sp.to_host();
  auto b = m.transform_expression(z0, "2_smile").sp.to_host();
  CHECK(a == b);
  auto age_out = fx.host("forward/age_edit/out");
  for (int i = 0; i < 3; ++i) {
    auto out = m.decode(m.transform_age(z0, 0.5f * float(i))).to_host();
    std::vector<float> w(age_out.begin() + long(per) * i, age_out.begin() + long(per) * (i + 1));
    CHECK(max_abs_diff(out, w) <= 1e-4 * max_abs(w) + 1e-5);
  }
  CHECK(m.transform_age(z0, 42.f, AgeUnit::Years).sp.to_host() == m.transform_age(z0, 0.5f).sp.to_host());
  CHECK_THROWS_WITH(m.transform_age(z0, 80.f, AgeUnit::Years), doctest::Contains("outside the trained range"));
  CHECK_THROWS_WITH(m.transform_expression(z0, "2_smirk"), doctest::Contains("unknown expression '2_smirk'"));
  CHECK_THROWS_WITH(m.transform_expression(z0, std::vector<float>(30, 0.f)), doctest::Contains("29 (model) or 51"));
}

TEST_CASE("noise: fixed maps from a seed, saved and loaded, give identical decodes") {
  std::string d = tmpdir("noise");
  Model m(SemmConfig::small(), 3);
  NoGrad ng;
  for (auto& [n, t] : m.params())  // fresh noise strengths are 0: make the noise matter
    if (n.find("noise.weight") != std::string::npos) t.copy_from_host(std::vector<float>{0.5f}.data());
  Rng rng(9);
  Latent z{ops::normalize_channels(rng.normal({2, 8, 8, 8})), ops::normalize_channels(rng.normal({2, 16}))};
  m.set_fixed_noise(11);
  auto a = m.decode_host(z);
  m.save_noise(d + "/n.safetensors");
  m.set_fixed_noise(12);
  auto b = m.decode_host(z);
  m.load_noise(d + "/n.safetensors");
  auto c = m.decode_host(z);
  CHECK(a == c);
  CHECK(a != b);
  Rng train_rng(1);
  m.use_random_noise(&train_rng);
  CHECK(m.decode_host(z) != m.decode_host(z));  // fresh draws each call
}

TEST_CASE("tools/convert_checkpoint.py turns an original .pth into a checkpoint we load") {
  SEMM_REQUIRE_SHARED("checkpoint converter");
  if (std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0) {
    std::printf("SKIPPED (checkpoint converter): python3-torch is not installed\n");
    return;
  }
  std::string d = tmpdir("convert");
  std::string gold = semm::test::shared_dir() + "/golden/small";
  // a .pth exactly like the original's latest_checkpoint.pth: the full state dict, buffers included
  std::string make = "/usr/bin/python3 - <<'EOF'\n"
                     "import json, numpy as np, torch\n"
                     "g='" + gold + "'\n"
                     "m=json.load(open(g+'/manifest.json'))\n"
                     "sd={}\n"
                     "for t in m['tensors']:\n"
                     "  n=t['name']\n"
                     "  if n.startswith('state_dict/') and t.get('file'):\n"
                     "    sd[n[11:]]=torch.from_numpy(np.fromfile(g+'/'+t['file'],dtype='<f4').reshape(t['shape']).copy())\n"
                     "torch.save(sd,'" + d + "/latest_checkpoint.pth')\n"
                     "EOF";
  REQUIRE(std::system(make.c_str()) == 0);
  std::string conv = "/usr/bin/python3 " + std::string(SEMM_SOURCE_DIR) + "/tools/convert_checkpoint.py " + d +
                     "/latest_checkpoint.pth " + d + "/converted.safetensors";
  REQUIRE(std::system(conv.c_str()) == 0);
  Model m = Model::load(d + "/converted.safetensors");
  SemmConfig s = SemmConfig::small();
  CHECK(m.config().global_code_ch == s.global_code_ch);
  CHECK(m.config().netE_scale_capacity == s.netE_scale_capacity);
  CHECK(m.config().netD_scale_capacity == s.netD_scale_capacity);
  CHECK(m.config().netTAge_feature_dim == s.netTAge_feature_dim);
  Fixture fx(gold);
  for (auto& sp : param_specs(s)) CHECK_MESSAGE(m.params().at(sp.name).to_host() == fx.host("state_dict/" + sp.name), sp.name);
  CHECK(std::system(("/usr/bin/python3 " + std::string(SEMM_SOURCE_DIR) + "/tools/convert_checkpoint.py " + d +
                     "/nope.pth " + d + "/x.safetensors 2>/dev/null").c_str()) != 0);
  CHECK(!fs::exists(d + "/x.safetensors"));
}
