#include "semm/safetensors.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace semm {

void write_file_atomic(const std::string& path, const std::string& bytes) {
  std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(path + ": cannot open for writing");
    f.write(bytes.data(), std::streamsize(bytes.size()));
    f.flush();
    if (!f) {
      std::remove(tmp.c_str());
      throw std::runtime_error(path + ": write failed (disk full?)");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the temporary file into place");
  }
}

void write_safetensors(const std::string& path, const SafetensorsFile& f) {
  nlohmann::json h = nlohmann::json::object();
  if (!f.metadata.empty()) h["__metadata__"] = f.metadata;
  size_t off = 0;
  for (auto& [name, t] : f.tensors) {
    if (int64_t(t.data.size()) != numel_of(t.shape))
      throw std::invalid_argument(path + ": tensor '" + name + "' has " + std::to_string(t.data.size()) +
                                  " values for shape " + shape_str(t.shape));
    size_t bytes = t.data.size() * 4;
    h[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {off, off + bytes}}};
    off += bytes;
  }
  std::string header = h.dump();
  while ((8 + header.size()) % 8) header.push_back(' ');
  std::string out;
  out.reserve(8 + header.size() + off);
  uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out.push_back(char((n >> (8 * i)) & 0xff));
  out += header;
  for (auto& [name, t] : f.tensors) out.append(reinterpret_cast<const char*>(t.data.data()), t.data.size() * 4);
  write_file_atomic(path, out);
}

SafetensorsFile read_safetensors(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open (missing file?)");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string bytes = ss.str();
  if (bytes.size() < 8) throw std::runtime_error(path + ": truncated safetensors file (" + std::to_string(bytes.size()) + " bytes)");
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= uint64_t(uint8_t(bytes[size_t(i)])) << (8 * i);
  if (n > bytes.size() - 8) throw std::runtime_error(path + ": corrupt header length " + std::to_string(n) + " (file has " + std::to_string(bytes.size()) + " bytes)");
  nlohmann::json h;
  try {
    h = nlohmann::json::parse(bytes.substr(8, n));
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": corrupt safetensors header: " + e.what());
  }
  if (!h.is_object()) throw std::runtime_error(path + ": corrupt safetensors header (not a JSON object)");
  const size_t base = 8 + n, data_len = bytes.size() - base;
  SafetensorsFile f;
  std::vector<std::pair<size_t, size_t>> ranges;
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string& name = it.key();
    if (name == "__metadata__") {
      for (auto m = it->begin(); m != it->end(); ++m) {
        if (!m->is_string()) throw std::runtime_error(path + ": metadata '" + m.key() + "' is not a string");
        f.metadata[m.key()] = m->get<std::string>();
      }
      continue;
    }
    const auto& e = *it;
    try {
      std::string dtype = e.at("dtype").get<std::string>();
      if (dtype != "F32") throw std::runtime_error("dtype " + dtype + " (only F32 is supported)");
      Shape shape = e.at("shape").get<Shape>();
      auto off = e.at("data_offsets").get<std::vector<size_t>>();
      if (off.size() != 2 || off[0] > off[1]) throw std::runtime_error("bad data_offsets");
      if (off[1] > data_len)
        throw std::runtime_error("data [" + std::to_string(off[0]) + ", " + std::to_string(off[1]) +
                                 ") past the end of the file (truncated?)");
      int64_t count = numel_of(shape);
      if (off[1] - off[0] != size_t(count) * 4)
        throw std::runtime_error("shape " + shape_str(shape) + " needs " + std::to_string(count * 4) + " bytes, offsets give " +
                                 std::to_string(off[1] - off[0]));
      ranges.push_back({off[0], off[1]});
      HostTensor t;
      t.shape = shape;
      t.data.resize(size_t(count));
      std::memcpy(t.data.data(), bytes.data() + base + off[0], size_t(count) * 4);
      f.tensors[name] = std::move(t);
    } catch (const std::exception& ex) {
      throw std::runtime_error(path + ": tensor '" + name + "': " + ex.what());
    }
  }
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second) throw std::runtime_error(path + ": overlapping tensor data ranges");
  return f;
}

}  // namespace semm
