#include "semm/distributed.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

#ifdef SEMM_HAVE_MPI
#include <mpi.h>
#endif

namespace semm {

namespace {
Comm g_world;
#ifdef SEMM_HAVE_MPI
bool g_mpi = false;

// Waits for a request with a deadline: a rank that died must not hang the others forever.
void wait_or_abort(MPI_Request* reqs, int n, double timeout, const char* what) {
  auto t0 = std::chrono::steady_clock::now();
  int done = 0;
  while (true) {
    if (MPI_Testall(n, reqs, &done, MPI_STATUSES_IGNORE) != MPI_SUCCESS) {
      std::fprintf(stderr, "semm: MPI %s failed (a rank died?); stopping\n", what);
      MPI_Abort(MPI_COMM_WORLD, 4);
    }
    if (done) return;
    double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (s > timeout) {
      std::fprintf(stderr, "semm: MPI %s did not complete within %.0f s (a rank died or hangs); stopping\n", what, timeout);
      MPI_Abort(MPI_COMM_WORLD, 4);
    }
    std::this_thread::sleep_for(std::chrono::microseconds(s < 0.01 ? 10 : 500));
  }
}
#endif
}  // namespace

void Comm::init(int* argc, char*** argv) {
#ifdef SEMM_HAVE_MPI
  if (std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE")) {
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    g_mpi = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &g_world.rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &g_world.size_);
    const char* lr = std::getenv("OMPI_COMM_WORLD_LOCAL_RANK");
    g_world.local_rank_ = lr ? std::atoi(lr) : g_world.rank_;
  }
#endif
  (void)argc, (void)argv;
  // PoCL's kernel cache is not safe to share between processes: each rank gets its own folder,
  // below the user's POCL_CACHE_DIR when one is set
  if (g_world.size_ > 1) {
    const char* base = std::getenv("POCL_CACHE_DIR");
    const char* tmp = std::getenv("TMPDIR");
    std::string dir = base && *base ? std::string(base) + "/rank" + std::to_string(g_world.rank_)
                                    : std::string(tmp ? tmp : "/tmp") + "/semm-pocl-cache-rank" + std::to_string(g_world.rank_);
    setenv("POCL_CACHE_DIR", dir.c_str(), 1);
  }
}

void Comm::finalize() {
#ifdef SEMM_HAVE_MPI
  if (g_mpi) MPI_Finalize();
  g_mpi = false;
#endif
}

Comm& Comm::world() { return g_world; }

void Comm::allreduce_tensors(const std::vector<Tensor>& ts) {
  if (size_ == 1) return;
#ifdef SEMM_HAVE_MPI
  Runtime::get().finish();  // the queued backward pass is compute, not communication
  auto t0 = std::chrono::steady_clock::now();
  auto q = Runtime::get().queue();
  std::vector<void*> ptrs(ts.size());
  std::vector<MPI_Request> reqs(ts.size());
  for (size_t i = 0; i < ts.size(); ++i) {
    cl_int err = CL_SUCCESS;
    size_t bytes = size_t(ts[i].numel()) * 4;
    ptrs[i] = clEnqueueMapBuffer(q, ts[i].mem(), CL_TRUE, CL_MAP_READ | CL_MAP_WRITE, 0, bytes, 0, nullptr, nullptr, &err);
    cl_check(err, "clEnqueueMapBuffer");
    MPI_Iallreduce(MPI_IN_PLACE, ptrs[i], int(ts[i].numel()), MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD, &reqs[i]);
    bytes_reduced += bytes;
  }
  wait_or_abort(reqs.data(), int(reqs.size()), timeout_s, "allreduce");
  for (size_t i = 0; i < ts.size(); ++i)
    cl_check(clEnqueueUnmapMemObject(q, ts[i].mem(), ptrs[i], 0, nullptr, nullptr), "clEnqueueUnmapMemObject");
  allreduce_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
#endif
}

void Comm::allreduce_sum(std::vector<float>& v) {
  if (size_ == 1) return;
#ifdef SEMM_HAVE_MPI
  MPI_Request r;
  MPI_Iallreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD, &r);
  wait_or_abort(&r, 1, timeout_s, "allreduce");
#endif
}

void Comm::broadcast_tensors(const std::vector<Tensor>& ts, int root) {
  if (size_ == 1) return;
#ifdef SEMM_HAVE_MPI
  for (auto& t : ts) {
    std::vector<float> h = t.to_host();
    MPI_Request r;
    MPI_Ibcast(h.data(), int(h.size()), MPI_FLOAT, root, MPI_COMM_WORLD, &r);
    wait_or_abort(&r, 1, timeout_s, "broadcast");
    Tensor(t).copy_from_host(h.data());
  }
#else
  (void)ts, (void)root;
#endif
}

std::vector<double> Comm::allgather(double v) {
  std::vector<double> all(size_t(size_), v);
#ifdef SEMM_HAVE_MPI
  if (size_ > 1) {
    MPI_Request r;
    MPI_Iallgather(&v, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, MPI_COMM_WORLD, &r);
    wait_or_abort(&r, 1, timeout_s, "allgather");
  }
#endif
  return all;
}

std::vector<std::string> Comm::gather_strings(const std::string& s) {
  if (size_ == 1) return {s};
  std::vector<std::string> out;
#ifdef SEMM_HAVE_MPI
  int n = int(s.size());
  std::vector<int> lens(static_cast<size_t>(size_));
  MPI_Request r;
  MPI_Iallgather(&n, 1, MPI_INT, lens.data(), 1, MPI_INT, MPI_COMM_WORLD, &r);
  wait_or_abort(&r, 1, timeout_s, "gather");
  std::vector<int> offs(static_cast<size_t>(size_), 0);
  int total = 0;
  for (int i = 0; i < size_; ++i) offs[size_t(i)] = total, total += lens[size_t(i)];
  std::string all(size_t(total), '\0');
  MPI_Iallgatherv(s.data(), n, MPI_CHAR, all.data(), lens.data(), offs.data(), MPI_CHAR, MPI_COMM_WORLD, &r);
  wait_or_abort(&r, 1, timeout_s, "gather");
  for (int i = 0; i < size_; ++i) out.push_back(all.substr(size_t(offs[size_t(i)]), size_t(lens[size_t(i)])));
#endif
  return out;
}

std::string Comm::broadcast_string(const std::string& s, int root) {
  if (size_ == 1) return s;
  std::string out = s;
#ifdef SEMM_HAVE_MPI
  int n = int(s.size());
  MPI_Request r;
  MPI_Ibcast(&n, 1, MPI_INT, root, MPI_COMM_WORLD, &r);
  wait_or_abort(&r, 1, timeout_s, "broadcast");
  out.resize(size_t(n));
  MPI_Ibcast(out.data(), n, MPI_CHAR, root, MPI_COMM_WORLD, &r);
  wait_or_abort(&r, 1, timeout_s, "broadcast");
#else
  (void)root;
#endif
  return out;
}

void Comm::barrier() {
#ifdef SEMM_HAVE_MPI
  if (size_ > 1) {
    MPI_Request r;
    MPI_Ibarrier(MPI_COMM_WORLD, &r);
    wait_or_abort(&r, 1, timeout_s, "barrier");
  }
#endif
}

uint64_t parameter_hash(const std::vector<Tensor>& params) {
  uint64_t h = 1469598103934665603ull;
  for (auto& p : params) {
    auto v = p.to_host();
    const unsigned char* b = reinterpret_cast<const unsigned char*>(v.data());
    for (size_t i = 0; i < v.size() * 4; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  return h;
}

}  // namespace semm
