// safetensors: an 8-byte little-endian header length, a JSON header
// {"__metadata__": {str: str}, name: {"dtype": "F32", "shape": [...], "data_offsets": [b, e]}},
// then the raw little-endian tensor bytes. Readable by Python's safetensors and PyTorch users.
#pragma once
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "host/tensor.h"

namespace semm {

struct HostTensor {
  Shape shape;
  std::vector<float> data;
};

struct SafetensorsFile {
  std::map<std::string, std::string> metadata;
  std::map<std::string, HostTensor> tensors;
};

// Writes to "<path>.tmp-<pid>" and renames, so a crash never leaves a half-written file.
void write_safetensors(const std::string& path, const SafetensorsFile& f);

// A tensor of write_safetensors_streamed: its shape and either its host values or a function
// that fetches them (called once, in file order, so one tensor at a time is on the host).
struct TensorSource {
  Shape shape;
  const std::vector<float>* host = nullptr;
  std::function<std::vector<float>()> fetch;
};
void write_safetensors_streamed(const std::string& path, const std::map<std::string, std::string>& metadata,
                                const std::map<std::string, TensorSource>& tensors);
// Validates the header (size, JSON, dtype F32, shapes against offsets, bounds, overlaps) and
// throws a message naming the file and the tensor on any problem.
SafetensorsFile read_safetensors(const std::string& path);

// Writes bytes to path atomically (temp file in the same folder + rename).
void write_file_atomic(const std::string& path, const std::string& bytes);

}  // namespace semm
