// OpenCL runtime: device choice, checked calls, program cache, caching buffer allocator.
#pragma once
#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "buffer_pool.h"

namespace semm {

// Every failed OpenCL call throws this, naming the call and the error (e.g. CL_OUT_OF_RESOURCES).
class ClError : public std::runtime_error {
 public:
  ClError(const std::string& call, cl_int code, const std::string& detail = "");
  cl_int code() const { return code_; }

 private:
  cl_int code_;
};

const char* cl_error_name(cl_int code);
inline void cl_check(cl_int err, const char* call) {
  if (err != CL_SUCCESS) throw ClError(call, err);
}

struct DeviceInfo {
  int platform = 0, device = 0;
  std::string platform_name, name, vendor, driver_version, version;
  bool is_gpu = false, is_cpu = false;
  size_t global_mem = 0, max_alloc = 0, max_work_group = 0, local_mem = 0;
  int compute_units = 0;
  int native_floats = 0;  // CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT (PoCL: 16 with AVX-512, 8 with AVX2)
};
std::vector<DeviceInfo> list_devices();
std::string describe(const DeviceInfo& d);

// Which shape of kernels to use for GEMM / convolution: CPU-shaped (work-group size 1,
// wide per-work-item register blocks, no barriers) or GPU-shaped (local-memory tiles).
enum class KernelFlavor { Cpu, Gpu };

// A device buffer: a block of the pool. Returned to the pool (not released) when the last owner drops it.
class Buffer {
 public:
  Buffer(BufferPool::Block* b, unsigned runtime_generation)
      : block_(b), mem_(BufferPool::mem(b)), bytes_(BufferPool::size(b)), generation_(runtime_generation) {}
  ~Buffer();
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  cl_mem mem() const { return mem_; }
  size_t bytes() const { return bytes_; }

 private:
  BufferPool::Block* block_;
  cl_mem mem_;
  size_t bytes_;
  unsigned generation_;  // which Runtime's pool it came from (Runtime::init replaces the runtime)
};
using BufferPtr = std::shared_ptr<Buffer>;

class Runtime {
 public:
  // The process-wide runtime, created on first use from $SEMM_DEVICE / $SEMM_KERNELS.
  static Runtime& get();
  // Re-initialise on a given device spec ("<platform>:<device>", a name substring, "cpu", "gpu").
  static Runtime& init(const std::string& device_spec);
  ~Runtime();

  cl_context context() const { return ctx_; }
  cl_device_id device() const { return dev_; }
  cl_command_queue queue() const { return queue_; }
  const DeviceInfo& info() const { return info_; }
  KernelFlavor flavor() const { return flavor_; }
  // Vector width (floats) the CPU-shaped kernels' register blocks are sized for: 16 (32 zmm
  // registers, AVX-512) or 8 (16 ymm registers, AVX2 and narrower). A float16 accumulator takes
  // two registers at 8, so every tile is chosen per width. SEMM_SIMD=8|16 overrides (A/B runs,
  // tests of the other width's builds).
  int simd() const { return simd_; }
  void set_simd(int floats) { simd_ = floats; }
  // Bytes of one core's L2 cache on a CPU device (the host's, from sysconf), for cache blocking.
  size_t l2_bytes() const { return l2_bytes_; }
  // ... and of the last-level (L3) cache, 0 when the host does not say (or on other devices).
  size_t l3_bytes() const { return l3_bytes_; }
  void set_flavor(KernelFlavor f) { flavor_ = f; }
  bool verbose() const { return verbose_; }
  // Whether a kernel writing `bytes` of fresh output should use streaming stores (cl/stream_store.cl):
  // PoCL CPU devices only, outputs of at least SEMM_NT_MIN_BYTES (16 MiB by default; "off"
  // disables). Tests lower the bound to cover the path on small shapes.
  bool stream_stores(size_t bytes) const { return nt_ok_ && flavor_ == KernelFlavor::Cpu && bytes >= nt_min_bytes_; }
  void set_stream_store_min_bytes(size_t bytes) { nt_min_bytes_ = bytes; }
  size_t stream_store_min_bytes() const { return nt_min_bytes_; }

  // A kernel from cl/<program>.cl built with the given -D options; built once per process
  // per (device, driver, options) and cached.
  cl_kernel kernel(const std::string& program, const std::string& name, const std::string& options = "");

  // Builds a program from source text (label names it in errors; a failure carries the build log).
  cl_program compile(const std::string& label, const std::string& source, const std::string& options = "");

  BufferPtr alloc(size_t bytes);  // caching allocator: no clCreateBuffer per op in steady state
  void release_to_pool(BufferPool::Block* b) { pool_.release(b); }
  unsigned generation() const { return generation_; }
  void empty_cache();
  MemoryStats memory() const;
  void reset_peak();

  void finish();
  void flush();

  // SEMM_PROFILE=1: every launch is timed (and serialised); a per-kernel table is printed at exit.
  // SEMM_PROFILE=2: the table is per kernel and global size (which layer shape costs what).
  bool profiling() const { return profiling_; }
  void record_profile(cl_kernel k, cl_event ev, const std::vector<size_t>& global);
  void print_profile() const;
  void reset_profile() { profile_.clear(); }
  // Appended to the next launch's entry under SEMM_PROFILE=2 (e.g. which elementwise op ran);
  // make() builds the text and runs only then (launch paths pay nothing otherwise).
  template <class MakeTag>
  void set_profile_tag(MakeTag&& make) {
    if (profile_shapes_) profile_tag_ = make();
  }

 private:
  explicit Runtime(const std::string& spec);
  cl_program program(const std::string& name, const std::string& options);

  cl_platform_id platform_ = nullptr;
  cl_device_id dev_ = nullptr;
  cl_context ctx_ = nullptr;
  cl_command_queue queue_ = nullptr;
  DeviceInfo info_;
  KernelFlavor flavor_ = KernelFlavor::Cpu;
  int simd_ = 16;
  size_t l2_bytes_ = size_t(1) << 20, l3_bytes_ = 0;
  bool verbose_ = true;
  bool nt_ok_ = false;
  size_t nt_min_bytes_ = size_t(16) << 20;
  bool profiling_ = false;
  bool profile_shapes_ = false;
  std::string profile_tag_;
  std::map<std::string, std::pair<double, long>> profile_;
  std::map<std::string, cl_program> programs_;
  std::map<std::string, cl_kernel> kernels_;
  BufferPool pool_;
  unsigned generation_ = 0;
};

// Kernel-argument helpers: launch(k, {global...}, {local...}, args...).
namespace detail {
inline void set_arg(cl_kernel k, cl_uint i, cl_mem m) { cl_check(clSetKernelArg(k, i, sizeof(cl_mem), &m), "clSetKernelArg"); }
inline void set_arg(cl_kernel k, cl_uint i, int v) { cl_check(clSetKernelArg(k, i, sizeof(int), &v), "clSetKernelArg"); }
inline void set_arg(cl_kernel k, cl_uint i, unsigned v) { cl_check(clSetKernelArg(k, i, sizeof(unsigned), &v), "clSetKernelArg"); }
inline void set_arg(cl_kernel k, cl_uint i, float v) { cl_check(clSetKernelArg(k, i, sizeof(float), &v), "clSetKernelArg"); }
inline void set_arg(cl_kernel k, cl_uint i, long v) {
  cl_long x = v;
  cl_check(clSetKernelArg(k, i, sizeof(cl_long), &x), "clSetKernelArg");
}
// a __local buffer of n bytes (the argument has no value; each work-group gets its own)
struct LocalBytes {
  size_t n;
};
inline void set_arg(cl_kernel k, cl_uint i, LocalBytes b) { cl_check(clSetKernelArg(k, i, b.n, nullptr), "clSetKernelArg"); }
inline void set_args(cl_kernel, cl_uint) {}
template <class T, class... R>
void set_args(cl_kernel k, cl_uint i, T v, R... rest) {
  set_arg(k, i, v);
  set_args(k, i + 1, rest...);
}
}  // namespace detail

void enqueue(cl_kernel k, const std::vector<size_t>& global, const std::vector<size_t>& local);

template <class... A>
void launch(cl_kernel k, const std::vector<size_t>& global, const std::vector<size_t>& local, A... args) {
  detail::set_args(k, 0, args...);
  enqueue(k, global, local);
}

inline size_t round_up(size_t x, size_t m) { return (x + m - 1) / m * m; }
inline size_t ceil_div(size_t a, size_t b) { return (a + b - 1) / b; }

}  // namespace semm
