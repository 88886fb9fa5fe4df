// The caching device allocator, in the shape of PyTorch's: a few big cl_mem arenas cut into
// blocks (OpenCL sub-buffers), best fit, split on allocation, merged with free neighbours on
// release. A pool of whole buffers in fixed size classes held 3x the peak in use at the paper
// config (each class kept its own freed buffers); blocks that split and merge do not.
#pragma once
#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

namespace semm {

struct MemoryStats {
  size_t in_use = 0, peak_in_use = 0;  // bytes in live blocks (sizes rounded up)
  size_t cached = 0;                   // bytes held in free blocks, ready for reuse
  size_t peak_held = 0;                // max of in_use + cached: the device memory the pool holds
  size_t allocations = 0;              // clCreateBuffer calls (arenas)
  size_t reuses = 0;                   // allocations served from free blocks
};

class BufferPool {
 public:
  struct Block;
  BufferPool() = default;
  ~BufferPool();
  BufferPool(const BufferPool&) = delete;
  BufferPool& operator=(const BufferPool&) = delete;
  // align: the device's base-address alignment in bytes (sub-buffer origins must be multiples of it).
  void init(cl_context ctx, size_t align);

  // A block of at least `bytes` bytes and its cl_mem; throws ClError when the device is out of memory.
  Block* acquire(size_t bytes);
  static cl_mem mem(const Block* b);
  static size_t size(const Block* b);
  void release(Block* b);
  void empty_cache();  // gives wholly free arenas back to the driver
  void clear();        // releases everything (blocks still owned leak; their owners must not come back)
  MemoryStats stats() const;
  void reset_peak();

 private:
  struct Arena {
    cl_mem mem = nullptr;
    size_t bytes = 0, id = 0;
  };
  using Key = std::tuple<size_t, size_t, size_t>;  // (size, arena id, offset): best fit, deterministic
  static Key key_of(const Block* b);
  std::map<Key, Block*>& free_set(bool small) { return small ? free_small_ : free_large_; }
  Block* new_arena(size_t size, bool small);
  void drop_sub(Block* b);
  void release_locked(Block* b);
  void empty_cache_locked();

  cl_context ctx_ = nullptr;
  size_t round_ = 512;
  size_t next_arena_id_ = 0;
  mutable std::mutex mu_;
  std::map<Key, Block*> free_small_, free_large_;
  std::vector<std::unique_ptr<Arena>> arenas_;
  MemoryStats stats_;
  size_t held_ = 0;
};

}  // namespace semm
