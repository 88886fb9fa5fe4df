// Lists the OpenCL platforms and devices; SEMM_DEVICE=<platform>:<device> or a name substring
// selects one for every semm program.
#include <cstdio>

#include "host/runtime.h"

int main() {
  try {
    auto all = semm::list_devices();
    if (all.empty()) {
      std::printf("no OpenCL devices found (install an ICD, e.g. pocl-opencl-icd)\n");
      return 1;
    }
    for (auto& d : all) std::printf("%s\n", semm::describe(d).c_str());
    std::printf("default: %s\n", semm::Runtime::get().info().name.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semm-devices: %s\n", e.what());
    return 1;
  }
}
