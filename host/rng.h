// Seeded counter-based RNG (Philox4x32-10) on the device, plus a bit-exact host mirror.
#pragma once
#include <cstdint>
#include <vector>

#include "host/tensor.h"

namespace semm {

// A stream: (seed, offset). Each draw of n numbers uses the current offset and advances it by
// one, so a run is reproducible from (seed, offset) alone: save both to resume exactly.
class Rng {
 public:
  explicit Rng(uint64_t seed = 0, uint64_t offset = 0) : seed_(seed), offset_(offset) {}
  Tensor normal(const Shape& shape, float mean = 0.f, float std = 1.f);
  Tensor uniform(const Shape& shape, float lo = 0.f, float hi = 1.f);
  // The same numbers as uniform(), drawn on the host (values the host must know, e.g. target ages).
  std::vector<float> uniform_host(size_t n, float lo = 0.f, float hi = 1.f);
  uint64_t seed() const { return seed_; }
  uint64_t offset() const { return offset_; }
  void set_state(uint64_t seed, uint64_t offset) {
    seed_ = seed;
    offset_ = offset;
  }

 private:
  uint64_t seed_, offset_;
};

// Host mirror of cl/rng.cl for one draw (same numbers bit for bit).
std::vector<float> rng_host(uint64_t seed, uint64_t offset, size_t n, bool normal, float a, float b);

}  // namespace semm
