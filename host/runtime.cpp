#include "host/runtime.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include <sched.h>
#include <unistd.h>

namespace semm {
namespace detail {
const std::map<std::string, std::string>& embedded_kernels();
}

const char* cl_error_name(cl_int code) {
  switch (code) {
#define E(x) \
  case x:    \
    return #x;
    E(CL_SUCCESS) E(CL_DEVICE_NOT_FOUND) E(CL_DEVICE_NOT_AVAILABLE) E(CL_COMPILER_NOT_AVAILABLE)
    E(CL_MEM_OBJECT_ALLOCATION_FAILURE) E(CL_OUT_OF_RESOURCES) E(CL_OUT_OF_HOST_MEMORY)
    E(CL_PROFILING_INFO_NOT_AVAILABLE) E(CL_MEM_COPY_OVERLAP) E(CL_IMAGE_FORMAT_MISMATCH)
    E(CL_IMAGE_FORMAT_NOT_SUPPORTED) E(CL_BUILD_PROGRAM_FAILURE) E(CL_MAP_FAILURE)
    E(CL_MISALIGNED_SUB_BUFFER_OFFSET) E(CL_EXEC_STATUS_ERROR_FOR_EVENTS_IN_WAIT_LIST)
    E(CL_COMPILE_PROGRAM_FAILURE) E(CL_LINKER_NOT_AVAILABLE) E(CL_LINK_PROGRAM_FAILURE)
    E(CL_DEVICE_PARTITION_FAILED) E(CL_KERNEL_ARG_INFO_NOT_AVAILABLE) E(CL_INVALID_VALUE)
    E(CL_INVALID_DEVICE_TYPE) E(CL_INVALID_PLATFORM) E(CL_INVALID_DEVICE) E(CL_INVALID_CONTEXT)
    E(CL_INVALID_QUEUE_PROPERTIES) E(CL_INVALID_COMMAND_QUEUE) E(CL_INVALID_HOST_PTR)
    E(CL_INVALID_MEM_OBJECT) E(CL_INVALID_IMAGE_FORMAT_DESCRIPTOR) E(CL_INVALID_IMAGE_SIZE)
    E(CL_INVALID_SAMPLER) E(CL_INVALID_BINARY) E(CL_INVALID_BUILD_OPTIONS) E(CL_INVALID_PROGRAM)
    E(CL_INVALID_PROGRAM_EXECUTABLE) E(CL_INVALID_KERNEL_NAME) E(CL_INVALID_KERNEL_DEFINITION)
    E(CL_INVALID_KERNEL) E(CL_INVALID_ARG_INDEX) E(CL_INVALID_ARG_VALUE) E(CL_INVALID_ARG_SIZE)
    E(CL_INVALID_KERNEL_ARGS) E(CL_INVALID_WORK_DIMENSION) E(CL_INVALID_WORK_GROUP_SIZE)
    E(CL_INVALID_WORK_ITEM_SIZE) E(CL_INVALID_GLOBAL_OFFSET) E(CL_INVALID_EVENT_WAIT_LIST)
    E(CL_INVALID_EVENT) E(CL_INVALID_OPERATION) E(CL_INVALID_GL_OBJECT) E(CL_INVALID_BUFFER_SIZE)
    E(CL_INVALID_MIP_LEVEL) E(CL_INVALID_GLOBAL_WORK_SIZE) E(CL_INVALID_PROPERTY)
    E(CL_INVALID_IMAGE_DESCRIPTOR) E(CL_INVALID_COMPILER_OPTIONS) E(CL_INVALID_LINKER_OPTIONS)
    E(CL_INVALID_DEVICE_PARTITION_COUNT)
#undef E
    default:
      return "CL_UNKNOWN_ERROR";
  }
}

ClError::ClError(const std::string& call, cl_int code, const std::string& detail)
    : std::runtime_error(call + " failed: " + cl_error_name(code) + " (" + std::to_string(code) + ")" +
                         (detail.empty() ? "" : "\n" + detail)),
      code_(code) {}

static std::string device_string(cl_device_id d, cl_device_info what) {
  size_t n = 0;
  cl_check(clGetDeviceInfo(d, what, 0, nullptr, &n), "clGetDeviceInfo");
  std::string s(n, '\0');
  cl_check(clGetDeviceInfo(d, what, n, s.data(), nullptr), "clGetDeviceInfo");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

// PoCL's pthread device wakes its idle worker threads for every kernel; without pinning, Linux
// often wakes a worker on the CPU of the thread that signalled it, which keeps computing, and the
// worker starts only when the load balancer moves it, milliseconds later (measured on the 2-core
// CI machine: a 0.7 ms kernel got no help from the second core, a 6 ms one 1.7x). Pinning
// worker i to CPU i (POCL_AFFINITY=1) removes that. Done only when this process owns every CPU
// and is the only rank on its node, and never over the user's own setting.
static void pin_pocl_workers_by_default() {
  if (std::getenv("POCL_AFFINITY") || std::getenv("POCL_MAX_PTHREAD_COUNT")) return;
  for (const char* v : {"OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS_PER_NODE"}) {
    const char* n = std::getenv(v);
    if (n && std::atoi(n) > 1) return;
  }
  const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
  cpu_set_t set;
  if (ncpu < 2 || sched_getaffinity(0, sizeof set, &set) != 0) return;
  for (long c = 0; c < ncpu; ++c)
    if (c >= CPU_SETSIZE || !CPU_ISSET(int(c), &set)) return;
  setenv("POCL_AFFINITY", "1", 0);
}

static std::vector<cl_platform_id> platforms() {
  static const bool pinned = (pin_pocl_workers_by_default(), true);
  (void)pinned;
  cl_uint n = 0;
  cl_int err = clGetPlatformIDs(0, nullptr, &n);
  if (err == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || n == 0) return {};
  cl_check(err, "clGetPlatformIDs");
  std::vector<cl_platform_id> p(n);
  cl_check(clGetPlatformIDs(n, p.data(), nullptr), "clGetPlatformIDs");
  return p;
}

static std::vector<cl_device_id> devices_of(cl_platform_id p) {
  cl_uint n = 0;
  cl_int err = clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, 0, nullptr, &n);
  if (err == CL_DEVICE_NOT_FOUND || n == 0) return {};
  cl_check(err, "clGetDeviceIDs");
  std::vector<cl_device_id> d(n);
  cl_check(clGetDeviceIDs(p, CL_DEVICE_TYPE_ALL, n, d.data(), nullptr), "clGetDeviceIDs");
  return d;
}

static DeviceInfo query(cl_platform_id p, cl_device_id d, int pi, int di) {
  DeviceInfo info;
  info.platform = pi;
  info.device = di;
  size_t n = 0;
  cl_check(clGetPlatformInfo(p, CL_PLATFORM_NAME, 0, nullptr, &n), "clGetPlatformInfo");
  std::string pn(n, '\0');
  cl_check(clGetPlatformInfo(p, CL_PLATFORM_NAME, n, pn.data(), nullptr), "clGetPlatformInfo");
  while (!pn.empty() && pn.back() == '\0') pn.pop_back();
  info.platform_name = pn;
  info.name = device_string(d, CL_DEVICE_NAME);
  info.vendor = device_string(d, CL_DEVICE_VENDOR);
  info.driver_version = device_string(d, CL_DRIVER_VERSION);
  info.version = device_string(d, CL_DEVICE_VERSION);
  cl_device_type t = 0;
  cl_check(clGetDeviceInfo(d, CL_DEVICE_TYPE, sizeof(t), &t, nullptr), "clGetDeviceInfo");
  info.is_gpu = (t & CL_DEVICE_TYPE_GPU) != 0;
  info.is_cpu = (t & CL_DEVICE_TYPE_CPU) != 0;
  cl_ulong gm = 0, ma = 0;
  cl_check(clGetDeviceInfo(d, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof(gm), &gm, nullptr), "clGetDeviceInfo");
  cl_check(clGetDeviceInfo(d, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof(ma), &ma, nullptr), "clGetDeviceInfo");
  cl_ulong lm = 0;
  cl_check(clGetDeviceInfo(d, CL_DEVICE_LOCAL_MEM_SIZE, sizeof(lm), &lm, nullptr), "clGetDeviceInfo(CL_DEVICE_LOCAL_MEM_SIZE)");
  info.global_mem = gm;
  info.max_alloc = ma;
  info.local_mem = lm;
  cl_check(clGetDeviceInfo(d, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof(size_t), &info.max_work_group, nullptr),
           "clGetDeviceInfo");
  cl_uint cu = 0;
  cl_check(clGetDeviceInfo(d, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof(cu), &cu, nullptr), "clGetDeviceInfo");
  info.compute_units = int(cu);
  cl_uint nf = 0;
  cl_check(clGetDeviceInfo(d, CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT, sizeof(nf), &nf, nullptr),
           "clGetDeviceInfo(CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT)");
  info.native_floats = int(nf);
  return info;
}

std::vector<DeviceInfo> list_devices() {
  std::vector<DeviceInfo> out;
  auto ps = platforms();
  for (size_t pi = 0; pi < ps.size(); ++pi) {
    auto ds = devices_of(ps[pi]);
    for (size_t di = 0; di < ds.size(); ++di) out.push_back(query(ps[pi], ds[di], int(pi), int(di)));
  }
  return out;
}

std::string describe(const DeviceInfo& d) {
  std::ostringstream s;
  s << d.platform << ":" << d.device << "  " << d.name << "  [" << (d.is_gpu ? "GPU" : d.is_cpu ? "CPU" : "other")
    << ", " << d.platform_name << ", driver " << d.driver_version << ", " << d.compute_units << " CU, "
    << (d.global_mem >> 20) << " MiB, " << d.native_floats << "-float vectors]";
  return s.str();
}

static std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Resolves a device spec: "" (first GPU, else first CPU/any), "P:D", "gpu", "cpu", or a name substring.
static DeviceInfo choose(const std::vector<DeviceInfo>& all, const std::string& spec) {
  if (all.empty()) throw std::runtime_error("no OpenCL device found (is an ICD such as pocl-opencl-icd installed?)");
  auto colon = spec.find(':');
  if (colon != std::string::npos && colon > 0 && std::all_of(spec.begin(), spec.end(), [](char c) {
        return std::isdigit(static_cast<unsigned char>(c)) || c == ':';
      })) {
    int p = std::stoi(spec.substr(0, colon)), d = std::stoi(spec.substr(colon + 1));
    for (auto& x : all)
      if (x.platform == p && x.device == d) return x;
    throw std::runtime_error("SEMM_DEVICE=" + spec + ": no such platform:device (see semm-devices)");
  }
  std::string s = lower(spec);
  if (s.empty() || s == "gpu") {
    for (auto& x : all)
      if (x.is_gpu) return x;
    if (s == "gpu") throw std::runtime_error("SEMM_DEVICE=gpu: no GPU OpenCL device found");
    for (auto& x : all)
      if (x.is_cpu) return x;
    return all.front();
  }
  if (s == "cpu") {
    for (auto& x : all)
      if (x.is_cpu) return x;
    throw std::runtime_error("SEMM_DEVICE=cpu: no CPU OpenCL device found");
  }
  for (auto& x : all)
    if (lower(x.name).find(s) != std::string::npos || lower(x.platform_name).find(s) != std::string::npos) return x;
  throw std::runtime_error("SEMM_DEVICE=" + spec + ": no device name or platform contains it (see semm-devices)");
}

static std::unique_ptr<Runtime>& instance() {
  static std::unique_ptr<Runtime> rt;
  return rt;
}

Runtime& Runtime::get() {
  auto& rt = instance();
  if (!rt) {
    const char* env = std::getenv("SEMM_DEVICE");
    rt.reset(new Runtime(env ? env : ""));
  }
  return *rt;
}

Runtime& Runtime::init(const std::string& spec) {
  auto& rt = instance();
  rt.reset();
  rt.reset(new Runtime(spec));
  return *rt;
}

Runtime::Runtime(const std::string& spec) {
  auto all = list_devices();
  info_ = choose(all, spec);
  platform_ = platforms()[size_t(info_.platform)];
  dev_ = devices_of(platform_)[size_t(info_.device)];
  cl_int err = CL_SUCCESS;
  ctx_ = clCreateContext(nullptr, 1, &dev_, nullptr, nullptr, &err);
  cl_check(err, "clCreateContext");
  static unsigned generations = 0;
  generation_ = ++generations;
  cl_uint align_bits = 0;
  cl_check(clGetDeviceInfo(dev_, CL_DEVICE_MEM_BASE_ADDR_ALIGN, sizeof(align_bits), &align_bits, nullptr),
           "clGetDeviceInfo(CL_DEVICE_MEM_BASE_ADDR_ALIGN)");
  pool_.init(ctx_, align_bits / 8);
  const char* prof = std::getenv("SEMM_PROFILE");
  profiling_ = prof && *prof && std::string(prof) != "0";
  profile_shapes_ = profiling_ && std::string(prof) == "2";
  queue_ = clCreateCommandQueue(ctx_, dev_, profiling_ ? CL_QUEUE_PROFILING_ENABLE : 0, &err);
  cl_check(err, "clCreateCommandQueue");
  flavor_ = info_.is_gpu ? KernelFlavor::Gpu : KernelFlavor::Cpu;
  if (const char* k = std::getenv("SEMM_KERNELS")) {
    std::string v = lower(k);
    if (v == "cpu") flavor_ = KernelFlavor::Cpu;
    else if (v == "gpu") flavor_ = KernelFlavor::Gpu;
    else if (!v.empty()) throw std::runtime_error("SEMM_KERNELS must be 'cpu' or 'gpu', got '" + std::string(k) + "'");
  }
  simd_ = info_.native_floats >= 16 ? 16 : 8;
  if (const char* e = std::getenv("SEMM_SIMD")) {
    const std::string v = e;
    if (v == "8" || v == "16") simd_ = std::stoi(v);
    else if (!v.empty()) throw std::runtime_error("SEMM_SIMD must be '8' or '16', got '" + v + "'");
  }
  if (info_.is_cpu) {
    const long l2 = sysconf(_SC_LEVEL2_CACHE_SIZE);
    if (l2 >= (64 << 10)) l2_bytes_ = size_t(l2);
    const long l3 = sysconf(_SC_LEVEL3_CACHE_SIZE);
    if (l3 > 0) l3_bytes_ = size_t(l3);
  }
  // Streaming stores (cl/stream_store.cl) for outputs from 16 MiB: a standalone test alternating
  // both on the 2-core Xeon ran 8 MB alike, 2 MB slower, 32 MB and up faster. Every buffer and
  // sub-buffer origin must start a 64-byte line.
  nt_ok_ = info_.is_cpu && info_.platform_name.find("Portable Computing Language") != std::string::npos &&
           align_bits >= 512;
  if (const char* e = std::getenv("SEMM_NT_MIN_BYTES")) {
    const std::string v = e;
    if (v == "off") nt_min_bytes_ = ~size_t(0);
    else if (!v.empty() && v.find_first_not_of("0123456789") == std::string::npos) nt_min_bytes_ = std::stoull(v);
    else if (!v.empty()) throw std::runtime_error("SEMM_NT_MIN_BYTES must be a byte count or 'off', got '" + v + "'");
  }
  const char* quiet = std::getenv("SEMM_QUIET");
  verbose_ = !(quiet && *quiet && std::string(quiet) != "0");
  if (verbose_)
    std::fprintf(stderr, "semm: OpenCL device %s, %s kernels%s\n", describe(info_).c_str(),
                 flavor_ == KernelFlavor::Cpu ? "cpu-shaped" : "gpu-shaped",
                 flavor_ == KernelFlavor::Cpu ? (simd_ == 16 ? " (16-float tiles)" : " (8-float tiles)") : "");
}

Runtime::~Runtime() {
  if (queue_) clFinish(queue_);
  if (profiling_) print_profile();
  for (auto& k : kernels_) clReleaseKernel(k.second);
  for (auto& p : programs_) clReleaseProgram(p.second);
  pool_.clear();
  if (queue_) clReleaseCommandQueue(queue_);
  if (ctx_) clReleaseContext(ctx_);
}

cl_program Runtime::program(const std::string& name, const std::string& options) {
  std::string key = info_.name + "|" + info_.driver_version + "|" + name + "|" + options;
  auto it = programs_.find(key);
  if (it != programs_.end()) return it->second;
  auto& src = detail::embedded_kernels();
  auto s = src.find(name);
  if (s == src.end()) throw std::runtime_error("no embedded kernel source cl/" + name + ".cl");
  // Lines `#include "x.cl"` take the embedded cl/x.cl (one level: code shared by kernel files).
  std::string text;
  size_t at = 0;
  const std::string& body = s->second;
  while (at < body.size()) {
    size_t end = body.find('\n', at);
    if (end == std::string::npos) end = body.size();
    const std::string line = body.substr(at, end - at);
    const std::string tag = "#include \"";
    if (line.compare(0, tag.size(), tag) == 0 && line.size() > tag.size() + 4 &&
        line.compare(line.size() - 4, 4, ".cl\"") == 0) {
      const std::string inc = line.substr(tag.size(), line.size() - tag.size() - 4);
      auto f = src.find(inc);
      if (f == src.end())
        throw std::runtime_error("cl/" + name + ".cl includes cl/" + inc + ".cl, which is not embedded");
      text += f->second + "\n";
    } else {
      text += line + "\n";
    }
    at = end + 1;
  }
  cl_program p = compile("cl/" + name + ".cl", text, options);
  programs_[key] = p;
  return p;
}

cl_program Runtime::compile(const std::string& label, const std::string& source, const std::string& options) {
  // PoCL's clang warns at every float16 call on AVX2 ("changes the ABI"); these are calls inside
  // one kernel binary, so the ABI never meets other code. #line keeps the build log's line numbers.
  const bool pocl = info_.platform_name.find("Portable Computing Language") != std::string::npos;
  const std::string nt = nt_ok_ ? "#define SEMM_NT 1\n" : "";
  const std::string full = pocl ? nt + "#pragma clang diagnostic ignored \"-Wpsabi\"\n#line 1\n" + source : source;
  const char* text = full.c_str();
  size_t len = full.size();
  cl_int err = CL_SUCCESS;
  cl_program p = clCreateProgramWithSource(ctx_, 1, &text, &len, &err);
  cl_check(err, "clCreateProgramWithSource");
  std::string opts = "-cl-std=CL1.2 " + options;
  err = clBuildProgram(p, 1, &dev_, opts.c_str(), nullptr, nullptr);
  if (err != CL_SUCCESS) {
    size_t n = 0;
    clGetProgramBuildInfo(p, dev_, CL_PROGRAM_BUILD_LOG, 0, nullptr, &n);
    std::string log(n, '\0');
    clGetProgramBuildInfo(p, dev_, CL_PROGRAM_BUILD_LOG, n, log.data(), nullptr);
    clReleaseProgram(p);
    throw ClError("clBuildProgram(" + label + ", \"" + opts + "\")", err, "build log:\n" + log);
  }
  return p;
}

cl_kernel Runtime::kernel(const std::string& prog, const std::string& name, const std::string& options) {
  std::string key = prog + "|" + options + "|" + name;
  auto it = kernels_.find(key);
  if (it != kernels_.end()) return it->second;
  cl_program p = program(prog, options);
  cl_int err = CL_SUCCESS;
  cl_kernel k = clCreateKernel(p, name.c_str(), &err);
  if (err != CL_SUCCESS) throw ClError("clCreateKernel(" + name + " in cl/" + prog + ".cl)", err);
  kernels_[key] = k;
  return k;
}

Buffer::~Buffer() {
  auto& rt = instance();
  if (rt && rt->generation() == generation_) rt->release_to_pool(block_);  // else its runtime is gone
}

BufferPtr Runtime::alloc(size_t bytes) { return std::make_shared<Buffer>(pool_.acquire(bytes), generation_); }
void Runtime::empty_cache() { pool_.empty_cache(); }
MemoryStats Runtime::memory() const { return pool_.stats(); }
void Runtime::reset_peak() { pool_.reset_peak(); }

void Runtime::finish() { cl_check(clFinish(queue_), "clFinish"); }
void Runtime::flush() { cl_check(clFlush(queue_), "clFlush"); }

void Runtime::record_profile(cl_kernel k, cl_event ev, const std::vector<size_t>& global) {
  char buf[128] = {0};
  clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof(buf) - 1, buf, nullptr);
  std::string name = buf;
  if (profile_shapes_)
    for (size_t i = 0; i < global.size(); ++i) name += (i ? "x" : " ") + std::to_string(global[i]);
  if (!profile_tag_.empty()) name += " " + profile_tag_, profile_tag_.clear();
  cl_check(clWaitForEvents(1, &ev), "clWaitForEvents");
  cl_ulong a = 0, b = 0;
  clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_START, sizeof(a), &a, nullptr);
  clGetEventProfilingInfo(ev, CL_PROFILING_COMMAND_END, sizeof(b), &b, nullptr);
  clReleaseEvent(ev);
  auto& e = profile_[name];
  e.first += double(b - a) * 1e-6;
  e.second += 1;
}

void Runtime::print_profile() const {
  std::vector<std::pair<double, std::string>> v;
  double total = 0;
  for (auto& [n, e] : profile_) v.push_back({e.first, n}), total += e.first;
  std::sort(v.rbegin(), v.rend());
  std::fprintf(stderr, "semm profile (SEMM_PROFILE=1; launches serialised): %.1f ms in kernels\n", total);
  for (auto& [ms, n] : v)
    std::fprintf(stderr, "  %-40s %10.2f ms %6.1f %%  %8ld launches\n", n.c_str(), ms, 100 * ms / std::max(total, 1e-9),
                 profile_.at(n).second);
}

void enqueue(cl_kernel k, const std::vector<size_t>& global, const std::vector<size_t>& local) {
  auto& rt = Runtime::get();
  for (size_t g : global)
    if (g == 0) return;  // empty tensors: nothing to do
  cl_event ev = nullptr;
  cl_int err = clEnqueueNDRangeKernel(rt.queue(), k, cl_uint(global.size()), nullptr, global.data(),
                                      local.empty() ? nullptr : local.data(), 0, nullptr, rt.profiling() ? &ev : nullptr);
  if (err == CL_SUCCESS && ev) rt.record_profile(k, ev, global);
  if (err != CL_SUCCESS) {
    char name[128] = {0};
    clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof(name) - 1, name, nullptr);
    throw ClError(std::string("clEnqueueNDRangeKernel(") + name + ")", err);
  }
}

}  // namespace semm
