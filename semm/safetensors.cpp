#include "semm/safetensors.h"

#include <unistd.h>

#include <cstdio>
#include <algorithm>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace semm {

namespace {
// Writes through fill() into "<path>.tmp-<pid>" and renames it into place, so a crash or a full
// disk never leaves a half-written file at path.
void write_atomic(const std::string& path, const std::function<void(std::ofstream&)>& fill) {
  std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(path + ": cannot open for writing");
    try {
      fill(f);
    } catch (...) {
      f.close();
      std::remove(tmp.c_str());
      throw;
    }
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
}  // namespace

void write_file_atomic(const std::string& path, const std::string& bytes) {
  write_atomic(path, [&](std::ofstream& f) { f.write(bytes.data(), std::streamsize(bytes.size())); });
}

// The tensors stream into the file one at a time (a checkpoint of the paper config is ~290 MB:
// building it in memory first would add that much to the host peak, twice).
void write_safetensors_streamed(const std::string& path, const std::map<std::string, std::string>& metadata,
                                const std::map<std::string, TensorSource>& tensors) {
  nlohmann::json h = nlohmann::json::object();
  if (!metadata.empty()) h["__metadata__"] = metadata;
  size_t off = 0;
  for (auto& [name, t] : tensors) {
    if (t.host && int64_t(t.host->size()) != numel_of(t.shape))
      throw std::invalid_argument(path + ": tensor '" + name + "' has " + std::to_string(t.host->size()) +
                                  " values for shape " + shape_str(t.shape));
    size_t bytes = size_t(numel_of(t.shape)) * 4;
    h[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {off, off + bytes}}};
    off += bytes;
  }
  std::string header = h.dump();
  while ((8 + header.size()) % 8) header.push_back(' ');
  char len[8];
  const uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) len[i] = char((n >> (8 * i)) & 0xff);
  write_atomic(path, [&](std::ofstream& o) {
    o.write(len, 8);
    o.write(header.data(), std::streamsize(header.size()));
    for (auto& [name, t] : tensors) {
      std::vector<float> fetched;
      if (!t.host) fetched = t.fetch();
      const std::vector<float>& v = t.host ? *t.host : fetched;
      if (int64_t(v.size()) != numel_of(t.shape))
        throw std::invalid_argument(path + ": tensor '" + name + "' has " + std::to_string(v.size()) +
                                    " values for shape " + shape_str(t.shape));
      o.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
    }
  });
}

void write_safetensors(const std::string& path, const SafetensorsFile& f) {
  std::map<std::string, TensorSource> src;
  for (auto& [name, t] : f.tensors) src[name] = {t.shape, &t.data, nullptr};
  write_safetensors_streamed(path, f.metadata, src);
}

// Reads the header, then each tensor's bytes straight into its vector (no copy of the whole file).
SafetensorsFile read_safetensors(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open (missing file?)");
  in.seekg(0, std::ios::end);
  const size_t file_size = size_t(std::max<std::streamoff>(0, in.tellg()));
  in.seekg(0);
  if (file_size < 8) throw std::runtime_error(path + ": truncated safetensors file (" + std::to_string(file_size) + " bytes)");
  unsigned char len[8];
  in.read(reinterpret_cast<char*>(len), 8);
  uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= uint64_t(len[i]) << (8 * i);
  if (!in || n > file_size - 8)
    throw std::runtime_error(path + ": corrupt header length " + std::to_string(n) + " (file has " + std::to_string(file_size) + " bytes)");
  std::string header(size_t(n), '\0');
  in.read(header.data(), std::streamsize(n));
  if (!in) throw std::runtime_error(path + ": cannot read its header");
  nlohmann::json h;
  try {
    h = nlohmann::json::parse(header);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": corrupt safetensors header: " + e.what());
  }
  if (!h.is_object()) throw std::runtime_error(path + ": corrupt safetensors header (not a JSON object)");
  const size_t base = 8 + n, data_len = file_size - base;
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
      in.seekg(std::streamoff(base + off[0]));
      in.read(reinterpret_cast<char*>(t.data.data()), std::streamsize(size_t(count) * 4));
      if (!in) throw std::runtime_error("read failed");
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
