#include "buffer_pool.h"

#include <algorithm>
#include <string>

#include "runtime.h"

namespace semm {

namespace {
constexpr size_t kSmallRequest = size_t(1) << 20;  // up to 1 MiB: carved from 2 MiB arenas
constexpr size_t kSmallArena = size_t(2) << 20;
constexpr size_t kMidRequest = size_t(10) << 20;  // below 10 MiB: 20 MiB arenas; above: its own arena
constexpr size_t kMidArena = size_t(20) << 20;
constexpr size_t kLargeRound = size_t(2) << 20;
size_t round_to(size_t v, size_t m) { return (v + m - 1) / m * m; }
}  // namespace

struct BufferPool::Block {
  Arena* arena = nullptr;
  size_t offset = 0, size = 0;
  bool free = true, small = false;
  Block *prev = nullptr, *next = nullptr;  // neighbours in the arena, by offset
  cl_mem sub = nullptr;                    // the sub-buffer of exactly this region, kept while it is not cut
};

BufferPool::~BufferPool() { clear(); }

void BufferPool::clear() {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto* set : {&free_small_, &free_large_})
    for (auto& kb : *set) {
      drop_sub(kb.second);
      delete kb.second;
    }
  free_small_.clear(), free_large_.clear();
  for (auto& a : arenas_) clReleaseMemObject(a->mem);
  arenas_.clear();
  held_ = 0, stats_ = MemoryStats{};
}

void BufferPool::init(cl_context ctx, size_t align) {
  ctx_ = ctx;
  round_ = std::max<size_t>(512, round_to(align, size_t(128)));
}

cl_mem BufferPool::mem(const Block* b) { return b->sub; }
size_t BufferPool::size(const Block* b) { return b->size; }
BufferPool::Key BufferPool::key_of(const Block* b) { return Key{b->size, b->arena->id, b->offset}; }

BufferPool::Block* BufferPool::new_arena(size_t size, bool small) {
  const size_t bytes = small ? kSmallArena : size < kMidRequest ? kMidArena : round_to(size, kLargeRound);
  cl_int err = CL_SUCCESS;
  cl_mem m = clCreateBuffer(ctx_, CL_MEM_READ_WRITE, bytes, nullptr, &err);
  if (err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_RESOURCES) {
    empty_cache_locked();  // give wholly free arenas back and retry once
    m = clCreateBuffer(ctx_, CL_MEM_READ_WRITE, bytes, nullptr, &err);
  }
  if (err != CL_SUCCESS)
    throw ClError("clCreateBuffer(" + std::to_string(bytes) + " bytes)", err,
                  "device memory in use: " + std::to_string(stats_.in_use >> 20) + " MiB, held: " +
                      std::to_string(held_ >> 20) + " MiB");
  arenas_.push_back(std::make_unique<Arena>());
  Arena* a = arenas_.back().get();
  a->mem = m, a->bytes = bytes, a->id = next_arena_id_++;
  held_ += bytes;
  stats_.allocations++;
  stats_.peak_held = std::max(stats_.peak_held, held_);
  Block* b = new Block;
  b->arena = a, b->size = bytes, b->small = small;
  return b;
}

void BufferPool::drop_sub(Block* b) {
  if (b->sub) clReleaseMemObject(b->sub);  // queued kernels keep it alive until they finish
  b->sub = nullptr;
}

BufferPool::Block* BufferPool::acquire(size_t bytes) {
  const size_t size = round_to(std::max<size_t>(bytes, 1), round_);
  const bool small = size <= kSmallRequest;
  std::lock_guard<std::mutex> lock(mu_);
  auto& set = free_set(small);
  Block* b = nullptr;
  auto it = set.lower_bound(Key{size, 0, 0});
  if (it != set.end()) {
    b = it->second;
    set.erase(it);
    stats_.reuses++;
  } else {
    b = new_arena(size, small);
  }
  const size_t rest = b->size - size;
  if (rest >= (small ? round_ : kSmallRequest)) {  // cut: the tail stays free
    Block* t = new Block;
    t->arena = b->arena, t->offset = b->offset + size, t->size = rest, t->small = small;
    t->prev = b, t->next = b->next;
    if (b->next) b->next->prev = t;
    b->next = t;
    b->size = size;
    drop_sub(b);
    set.emplace(key_of(t), t);
  }
  b->free = false;
  stats_.in_use += b->size;
  stats_.peak_in_use = std::max(stats_.peak_in_use, stats_.in_use);
  if (!b->sub) {
    cl_buffer_region r{b->offset, b->size};
    cl_int err = CL_SUCCESS;
    b->sub = clCreateSubBuffer(b->arena->mem, CL_MEM_READ_WRITE, CL_BUFFER_CREATE_TYPE_REGION, &r, &err);
    if (err != CL_SUCCESS) {
      b->sub = nullptr;
      release_locked(b);
      throw ClError("clCreateSubBuffer(offset " + std::to_string(r.origin) + ", " + std::to_string(r.size) + " bytes)",
                    err);
    }
  }
  return b;
}

void BufferPool::release(Block* b) {
  std::lock_guard<std::mutex> lock(mu_);
  release_locked(b);
}

void BufferPool::release_locked(Block* b) {
  auto& set = free_set(b->small);
  if (!b->free) stats_.in_use -= b->size;
  b->free = true;
  auto absorb = [&](Block* left, Block* right) {  // right joins left; both free, right leaves the set
    set.erase(key_of(right));
    left->size += right->size;
    left->next = right->next;
    if (right->next) right->next->prev = left;
    drop_sub(left), drop_sub(right);
    delete right;
  };
  if (b->next && b->next->free) absorb(b, b->next);
  if (b->prev && b->prev->free) {
    Block* p = b->prev;
    set.erase(key_of(p));  // its key changes; b itself is not in the set, so absorb's erase finds nothing
    absorb(p, b);
    b = p;
  }
  set.emplace(key_of(b), b);
}

void BufferPool::empty_cache() {
  std::lock_guard<std::mutex> lock(mu_);
  empty_cache_locked();
}

void BufferPool::empty_cache_locked() {
  for (auto* set : {&free_small_, &free_large_})
    for (auto it = set->begin(); it != set->end();) {
      Block* b = it->second;
      if (b->prev || b->next) {
        ++it;
        continue;
      }
      Arena* a = b->arena;  // the block is the whole arena
      it = set->erase(it);
      drop_sub(b);
      delete b;
      clReleaseMemObject(a->mem);
      held_ -= a->bytes;
      arenas_.erase(std::find_if(arenas_.begin(), arenas_.end(), [&](auto& p) { return p.get() == a; }));
    }
}

MemoryStats BufferPool::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  MemoryStats s = stats_;
  s.cached = held_ - s.in_use;
  return s;
}

void BufferPool::reset_peak() {
  std::lock_guard<std::mutex> lock(mu_);
  stats_.peak_in_use = stats_.in_use;
  stats_.peak_held = held_;
}

}  // namespace semm
