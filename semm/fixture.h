// Reader of the golden fixture format (manifest.json + raw little-endian .f32 files) of the
// original implementation's reference dumps (../shared/golden/README.md).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "host/tensor.h"

namespace semm {

class Fixture {
 public:
  // Throws with the path when manifest.json is missing or malformed.
  explicit Fixture(const std::string& dir);
  bool has(const std::string& name) const;  // listed and not omitted
  Shape shape(const std::string& name) const;  // as listed (rank may exceed 4)
  std::vector<float> host(const std::string& name) const;
  // As a device tensor; leading singleton axes are dropped while the rank exceeds 4
  // (modulated-conv weights are stored (1, out, in, k, k)).
  Tensor tensor(const std::string& name, bool requires_grad = false) const;
  // Names under a prefix, e.g. "units/torgb/param/"
  std::vector<std::string> names(const std::string& prefix) const;
  const std::string& dir() const { return dir_; }
  const std::string& manifest_text() const { return text_; }

 private:
  struct Entry {
    Shape shape;
    std::string file;
  };
  std::string dir_, text_;
  std::map<std::string, Entry> entries_;
};

Shape squeeze_to_rank4(Shape s);

}  // namespace semm
