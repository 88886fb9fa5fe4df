#include "preprocess/expressions.h"

#include "preprocess/fs_util.h"
#include "semm/expressions.h"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace semm::prep {

// The table itself lives in semm/expressions.cpp (one copy for the model and the data); these
// are the array-typed views the data pipeline uses.
const std::array<std::string, kNumExpressions>& expression_names() { return semm::expression_names(); }

bool is_expression_name(const std::string& name) {
  for (const auto& n : expression_names())
    if (n == name) return true;
  return false;
}

int expression_index(const std::string& name) { return semm::expression_index(name); }
std::string mirrored_expression(const std::string& name) { return semm::mirror_expression(name); }
const std::array<int, kExpressionDim>& detail_bs_indices() { return semm::detail_bs_indices(); }

const std::array<float, kNumBlendshapes>& blendshape_row51(int e) {
  static const std::array<std::array<float, kNumBlendshapes>, kNumExpressions> table = [] {
    std::array<std::array<float, kNumBlendshapes>, kNumExpressions> t{};
    for (int i = 0; i < kNumExpressions; ++i) {
      auto w = semm::expression_weights51(i);
      std::copy(w.begin(), w.end(), t[size_t(i)].begin());
    }
    return t;
  }();
  if (e < 0 || e >= kNumExpressions) throw std::out_of_range("blendshape_row51: expression index out of range");
  return table[size_t(e)];
}

std::array<float, kExpressionDim> bs51_to_bs29(const std::array<float, kNumBlendshapes>& w51) {
  auto v = semm::weights51_to_29(std::vector<float>(w51.begin(), w51.end()));
  std::array<float, kExpressionDim> out{};
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

std::array<float, kExpressionDim> blendshape_row29(int e) { return bs51_to_bs29(blendshape_row51(e)); }

AgeTable AgeTable::load(const std::string& path) {
  require_file(path);
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open age list");
  AgeTable t;
  std::string line;
  int lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    std::string id, gender, age;
    if (!(ss >> id >> gender >> age))
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected 'id gender age', got '" + line + "'");
    if (age == "-") {
      t.ages_[id] = -1;
      continue;
    }
    try {
      size_t used = 0;
      const int a = std::stoi(age, &used);
      if (used != age.size() || a < 0) throw std::invalid_argument(age);
      t.ages_[id] = a;
    } catch (const std::exception&) {
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": bad age '" + age + "'");
    }
  }
  return t;
}

int AgeTable::age(const std::string& id) const {
  const auto it = ages_.find(id);
  return it == ages_.end() ? -1 : it->second;
}

float AgeTable::normalized_age(const std::string& id, std::mt19937_64& rng) const {
  const int a = age(id);
  if (a < 0) return std::uniform_real_distribution<float>(0.0f, 1.0f)(rng);
  const double jitter = std::normal_distribution<double>(0.0, 1.0)(rng);
  return float((double(a) + jitter - 16.0) / (68.0 - 16.0));
}

std::array<float, kLabelDim> make_label(int expression, float age_norm) {
  std::array<float, kLabelDim> l{};
  const auto bs = blendshape_row29(expression);
  for (int i = 0; i < kExpressionDim; ++i) l[size_t(i)] = bs[size_t(i)];
  l[kExpressionDim] = age_norm;
  return l;
}

}  // namespace semm::prep
