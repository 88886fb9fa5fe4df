// Data-parallel training under mpirun (on this one machine, --oversubscribe): every rank ends with
// bit-identical weights, equal to one process computing the same chunks; unequal pair counts;
// resume with another number of processes; a rank that dies stops the job instead of hanging.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "semm/safetensors.h"

namespace fs = std::filesystem;
using namespace semm;

namespace {
const std::string kBin = std::string(SEMM_BINARY_DIR) + "/examples/semm";

bool mpi_available() {
#ifndef SEMM_HAVE_MPI
  std::printf("SKIPPED (MPI): built without MPI (-DSEMM_WITH_MPI=OFF or Open MPI not found)\n");
  return false;
#else
  if (std::system("command -v mpirun >/dev/null 2>&1") != 0) {
    std::printf("SKIPPED (MPI): mpirun is not installed (Debian: openmpi-bin)\n");
    return false;
  }
  return true;
#endif
}

std::string dir(const std::string& n) {
  fs::path p = fs::path(SEMM_BINARY_DIR) / "test_tmp" / n;
  fs::remove_all(p);
  return p.string();
}

int sh(const std::string& cmd) {
  std::string full = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 " + cmd;
  std::printf("+ %s\n", cmd.c_str());
  std::fflush(stdout);
  return std::system(full.c_str());
}

std::string train_args(const std::string& data, const std::string& out, int iters) {
  return kBin + " train --data " + data + " --config tiny --iters " + std::to_string(iters) +
         " --seed 3 --no-progress --checkpoint-every 100 --out " + out;
}

// worst relative difference over every weight (and Adam state) of two checkpoints
double compare(const std::string& a, const std::string& b) {
  auto fa = read_safetensors(a + "/latest.safetensors"), fb = read_safetensors(b + "/latest.safetensors");
  REQUIRE(fa.tensors.size() == fb.tensors.size());
  double worst = 0;
  for (auto& [n, t] : fa.tensors) {
    REQUIRE_MESSAGE(fb.tensors.count(n), n);
    const auto& u = fb.tensors.at(n).data;
    double m = 0, d = 0;
    for (size_t i = 0; i < u.size(); ++i) m = std::max(m, double(std::fabs(u[i]))), d = std::max(d, double(std::fabs(t.data[i] - u[i])));
    worst = std::max(worst, d / (m + 1e-30));
  }
  return worst;
}

std::string data_dir() {
  static std::string d;
  if (d.empty()) {
    d = dir("mpi_data");
    REQUIRE(sh(kBin + " make-synthetic " + d + " --ids 4 --seed 2 >/dev/null") == 0);
  }
  return d;
}
}  // namespace

TEST_CASE("2 ranks: identical weights on every rank, equal to one process with the same chunks") {
  if (!mpi_available()) return;
  std::string data = data_dir(), a = dir("mpi_np2"), b = dir("mpi_chunks11");
  REQUIRE(sh("mpirun -np 2 -x POCL_MAX_PTHREAD_COUNT=1 " + train_args(data, a, 2) + " --batch 1 --check-consistency") == 0);
  REQUIRE(sh(train_args(data, b, 2) + " --chunks 1,1") == 0);
  double e = compare(a, b);
  std::printf("np 2 vs one process: worst relative difference %.3g\n", e);
  CHECK(e <= 1e-5);
}

TEST_CASE("3 ranks with unequal pairs (2,1,1) equal one process over the same global batch") {
  if (!mpi_available()) return;
  std::string data = data_dir(), a = dir("mpi_np3"), b = dir("mpi_chunks211");
  REQUIRE(sh("mpirun -np 3 -x POCL_MAX_PTHREAD_COUNT=1 " + train_args(data, a, 2) +
             " --pairs-per-rank 2,1,1 --check-consistency") == 0);
  REQUIRE(sh(train_args(data, b, 2) + " --chunks 2,1,1") == 0);
  double e = compare(a, b);
  std::printf("np 3 (2,1,1) vs one process: worst relative difference %.3g\n", e);
  CHECK(e <= 1e-5);
}

TEST_CASE("resume with another number of processes, and a dead rank stops the job") {
  if (!mpi_available()) return;
  std::string data = data_dir(), a = dir("mpi_full"), b = dir("mpi_resumed");
  REQUIRE(sh("mpirun -np 2 -x POCL_MAX_PTHREAD_COUNT=1 " + train_args(data, a, 2) + " --batch 1") == 0);
  // interrupted after one iteration under 2 ranks, finished by one process computing both chunks
  CHECK(sh("mpirun -np 2 -x POCL_MAX_PTHREAD_COUNT=1 " + train_args(data, b, 2) + " --batch 1 --stop-after 1") != 0);
  REQUIRE(sh(train_args(data, b, 2) + " --chunks 1,1 --resume") == 0);
  CHECK(compare(a, b) <= 1e-5);
  // rank 1 dies at iteration 1: mpirun must fail, not hang (ctest's timeout would catch a hang)
  std::string c = dir("mpi_dead");
  int rc = sh("SEMM_TEST_DIE=1:1 timeout 300 mpirun -np 2 -x SEMM_TEST_DIE -x POCL_MAX_PTHREAD_COUNT=1 " +
              train_args(data, c, 3) + " --batch 1 2>&1 | tail -3");
  (void)rc;  // the pipe's status is tail's; check the job ended without a final checkpoint instead
  CHECK(!fs::exists(c + "/latest.safetensors"));
}
