// Writes what `semm train --data DIR --config C --seed S --batch P` starts from, for the PyTorch
// twin to train on (bench/torch_train_twin.py --train-batches, bench/compare_training.sh):
//   OUT/w0.safetensors  the initial weights (Model(config, seed), as semm train builds them)
//   OUT/batches.f32     the first K minibatches of the dataset sampler with that seed, raw float32,
//                       per batch real (2P,2,256,256), real_swap (2P,2,256,256), label (2P,30)
// semm train draws one batch per call (a D step, then a G step), so K = 2 x iterations.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "preprocess/dataset.h"
#include "semm/model.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  std::string data, config = "small", out;
  int pairs = 2, calls = 0;
  unsigned long long seed = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string a = argv[i], v = argv[i + 1];
    if (a == "--data") data = v;
    else if (a == "--config") config = v;
    else if (a == "--out") out = v;
    else if (a == "--batch") pairs = std::atoi(v.c_str());
    else if (a == "--calls") calls = std::atoi(v.c_str());
    else if (a == "--seed") seed = std::strtoull(v.c_str(), nullptr, 10);
    else return std::fprintf(stderr, "twin_batches: unknown option %s\n", a.c_str()), 2;
  }
  if (data.empty() || out.empty() || pairs < 1 || calls < 1) {
    std::fprintf(stderr, "usage: twin_batches --data DIR --out DIR --calls K [--config small] [--batch P] [--seed S]\n");
    return 2;
  }
  try {
    fs::create_directories(out);
    semm::Model model(semm::SemmConfig::by_name(config), seed);
    model.save((fs::path(out) / "w0.safetensors").string());
    semm::prep::DatasetOptions d;
    d.root = data, d.pairs_per_batch = pairs, d.seed = seed;
    semm::prep::FaceScapeDataset ds(d);
    const fs::path dst = fs::path(out) / "batches.f32", tmp = dst.string() + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary);
      for (int k = 0; k < calls; ++k) {
        semm::prep::Batch b = ds.next_batch();
        for (const auto* v : {&b.real, &b.real_swap, &b.label})
          f.write(reinterpret_cast<const char*>(v->data()), std::streamsize(v->size() * sizeof(float)));
      }
      if (!f.flush()) throw std::runtime_error(tmp.string() + ": write failed (disk full?)");
    }
    fs::rename(tmp, dst);
    std::printf("twin_batches: %s/w0.safetensors and %d batches of %d pairs in %s\n", out.c_str(), calls, pairs,
                dst.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "twin_batches: %s\n", e.what());
    return 1;
  }
  return 0;
}
