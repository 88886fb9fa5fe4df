#include "host/conv_raw.h"

namespace semm {
// Placeholder until the direct kernels land: every case falls back to im2col + GEMM.
bool conv2d_forward_direct_cpu(const ConvDesc&, cl_mem, cl_mem, cl_mem) { return false; }
bool conv2d_backward_data_direct_cpu(const ConvDesc&, cl_mem, cl_mem, cl_mem) { return false; }
bool conv2d_backward_weight_direct_cpu(const ConvDesc&, cl_mem, cl_mem, cl_mem) { return false; }
}  // namespace semm
