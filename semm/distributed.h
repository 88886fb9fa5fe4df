// Data-parallel training across processes with Open MPI (one rank per OpenCL device). Without
// MPI (or when not launched by mpirun) every call is the single-process no-op.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "host/tensor.h"

namespace semm {

class Comm {
 public:
  // Call first thing in main(): starts MPI when launched by mpirun and gives each rank its own
  // PoCL kernel cache (unless POCL_CACHE_DIR is set), before any OpenCL call.
  static void init(int* argc, char*** argv);
  static void finalize();
  static Comm& world();

  int rank() const { return rank_; }
  int size() const { return size_; }
  int local_rank() const { return local_rank_; }
  bool distributed() const { return size_ > 1; }

  // In-place sum over ranks of every tensor (staged through host memory by map / unmap, so a CPU
  // device copies nothing); one non-blocking collective per tensor, all in flight together.
  void allreduce_tensors(const std::vector<Tensor>& ts);
  void allreduce_sum(std::vector<float>& v);
  void broadcast_tensors(const std::vector<Tensor>& ts, int root = 0);
  std::vector<std::string> gather_strings(const std::string& s);  // on rank 0: every rank's string
  std::string broadcast_string(const std::string& s, int root = 0);
  std::vector<double> allgather(double v);
  void barrier();

  // collectives that do not complete within this many seconds abort the job with a message
  double timeout_s = 600;
  // statistics of allreduce_tensors
  double allreduce_seconds = 0;
  uint64_t bytes_reduced = 0;

 private:
  int rank_ = 0, size_ = 1, local_rank_ = 0;
};

// FNV-1a hash of every parameter's bytes (the cross-rank consistency check).
uint64_t parameter_hash(const std::vector<Tensor>& params);

}  // namespace semm
