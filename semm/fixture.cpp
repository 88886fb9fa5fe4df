#include "semm/fixture.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace semm {

Shape squeeze_to_rank4(Shape s) {
  while (s.size() > 4 && s.front() == 1) s.erase(s.begin());
  if (s.empty()) s = {1};
  return s;
}

Fixture::Fixture(const std::string& dir) : dir_(dir) {
  std::string path = dir + "/manifest.json";
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open fixture manifest");
  std::stringstream ss;
  ss << f.rdbuf();
  text_ = ss.str();
  nlohmann::json m;
  try {
    m = nlohmann::json::parse(text_);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": malformed JSON: " + e.what());
  }
  for (auto& t : m.at("tensors")) {
    if (t.contains("omitted") || t["file"].is_null()) continue;
    Entry e;
    for (auto& d : t["shape"]) e.shape.push_back(d.get<int64_t>());
    e.file = t["file"].get<std::string>();
    entries_[t["name"].get<std::string>()] = e;
  }
}

bool Fixture::has(const std::string& name) const { return entries_.count(name) > 0; }

Shape Fixture::shape(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) throw std::runtime_error(dir_ + ": no fixture tensor '" + name + "'");
  return it->second.shape;
}

std::vector<float> Fixture::host(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) throw std::runtime_error(dir_ + ": no fixture tensor '" + name + "'");
  int64_t n = 1;
  for (auto d : it->second.shape) n *= d;
  std::vector<float> v(static_cast<size_t>(n));
  std::string path = dir_ + "/" + it->second.file;
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  f.read(reinterpret_cast<char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
  if (!f || f.gcount() != std::streamsize(v.size() * sizeof(float)))
    throw std::runtime_error(path + ": short fixture file (expected " + std::to_string(v.size()) + " floats)");
  return v;
}

Tensor Fixture::tensor(const std::string& name, bool requires_grad) const {
  return Tensor::from_host(host(name), squeeze_to_rank4(shape(name)), requires_grad);
}

std::vector<std::string> Fixture::names(const std::string& prefix) const {
  std::vector<std::string> out;
  for (auto it = entries_.lower_bound(prefix); it != entries_.end() && it->first.compare(0, prefix.size(), prefix) == 0;
       ++it)
    out.push_back(it->first);
  return out;
}

}  // namespace semm
