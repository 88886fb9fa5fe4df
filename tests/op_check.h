// Table-driven op checking (after ggml's test-backend-ops): forward against a double host
// reference, gradients against central finite differences of that reference, and second
// derivatives of an R1-style penalty against nested finite differences.
#pragma once
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "host/ops.h"
#include "reference_ops.h"

namespace semm::test {

enum class Gen { Normal, Positive, AwayFromZero };

struct OpCase {
  std::string name;
  std::vector<Shape> inputs;
  std::function<Tensor(const std::vector<Tensor>&)> dev;
  std::function<ref::T(const std::vector<ref::T>&)> ref;
  std::vector<Gen> gen{};             // per input (default Normal)
  std::vector<int> no_grad_inputs{};  // inputs not differentiated (e.g. constants)
  bool second_order = false;
  int so_x = 0, so_w = -1;          // penalty sum((dL/dx_{so_x})^2) differentiated w.r.t. input so_w (-1: so_x)
};

struct CheckResult {
  double fwd_err = 0, grad_err = 0, so_err = 0;  // worst normalised errors
};

// Runs every check of one case; throws a doctest failure through CHECK inside.
CheckResult check_op(const OpCase& c, unsigned seed);

}  // namespace semm::test
