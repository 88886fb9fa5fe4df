#include "preprocess/dataset.h"

#include "preprocess/distance_field.h"
#include "preprocess/fs_util.h"
#include "preprocess/map_io.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace semm::prep {

bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit((unsigned char)a[i]) && std::isdigit((unsigned char)b[j])) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit((unsigned char)a[i2])) ++i2;
      while (j2 < b.size() && std::isdigit((unsigned char)b[j2])) ++j2;
      std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      na.erase(0, std::min(na.find_first_not_of('0'), na.size()));
      nb.erase(0, std::min(nb.find_first_not_of('0'), nb.size()));
      if (na.size() != nb.size()) return na.size() < nb.size();
      if (na != nb) return na < nb;
      i = i2, j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i, ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

namespace {

bool is_integer(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

// Expression stems of the .png files in a folder; throws for a non-expression file name.
std::set<std::string> expression_files(const fs::path& dir) {
  std::set<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() != ".png") continue;
    const std::string stem = e.path().stem().string();
    if (!is_expression_name(stem))
      throw std::runtime_error(e.path().string() + ": unknown expression name '" + stem +
                               "' (expected <k>_<name> of the 20 FaceScape expressions)");
    out.insert(stem);
  }
  return out;
}

bool exists_file(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

}  // namespace

FaceScapeDataset::FaceScapeDataset(DatasetOptions opt) : opt_(std::move(opt)) {
  if (opt_.pairs_per_batch <= 0) throw std::invalid_argument("FaceScapeDataset: pairs_per_batch must be > 0");
  std::error_code ec;
  if (!fs::is_directory(opt_.root, ec)) throw std::runtime_error(opt_.root + ": dataset folder not found");
  std::string info = opt_.info_list;
  if (info.empty() && exists_file((fs::path(opt_.root) / "info_list.txt").string()))
    info = (fs::path(opt_.root) / "info_list.txt").string();
  if (!info.empty()) ages_ = AgeTable::load(info);

  std::set<std::pair<std::string, std::string>> clean;
  if (!opt_.clean_list.empty()) {
    require_file(opt_.clean_list);
    std::ifstream f(opt_.clean_list);
    std::string line, id, exp;
    int lineno = 0;
    while (std::getline(f, line)) {
      ++lineno;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      std::istringstream ss(line);
      if (!(ss >> id >> exp))
        throw std::runtime_error(opt_.clean_list + ":" + std::to_string(lineno) + ": expected 'id expression'");
      clean.emplace(id, exp);
    }
  }

  std::vector<std::string> ids;
  for (const auto& e : fs::directory_iterator(opt_.root))
    if (e.is_directory() && fs::is_directory(e.path() / "dpmap")) ids.push_back(e.path().filename().string());
  std::sort(ids.begin(), ids.end(), natural_less);
  for (const auto& id : ids) {
    if (opt_.split != Split::All) {
      if (!is_integer(id))
        throw std::runtime_error((fs::path(opt_.root) / id).string() + ": identity folder name is not an integer (needed for the id % 10 split)");
      const bool test = std::stoull(id) % 10 == 0;
      if (test != (opt_.split == Split::Test)) continue;
    }
    const fs::path base = fs::path(opt_.root) / id;
    const auto dp = expression_files(base / "dpmap");
    const auto ln = expression_files(base / opt_.line_dir);
    for (const auto& e : ln)
      if (!dp.count(e))
        throw std::runtime_error((base / opt_.line_dir / (e + ".png")).string() +
                                 ": line map without its displacement map " + (base / "dpmap" / (e + ".png")).string());
    std::vector<std::string> exps(dp.begin(), dp.end());
    std::sort(exps.begin(), exps.end(), natural_less);
    for (const auto& e : exps) {
      if (!ln.count(e))
        throw std::runtime_error((base / "dpmap" / (e + ".png")).string() + ": displacement map without its line map " +
                                 (base / opt_.line_dir / (e + ".png")).string());
      if (!opt_.clean_list.empty() && !clean.count({id, e})) continue;
      samples_.push_back({id, e, dpmap_path(id, e), line_path(id, e)});
    }
  }
  if (opt_.shard_count > 1) {  // data-parallel ranks take disjoint shards (every shard_count-th sample)
    std::vector<Sample> mine;
    for (size_t i = 0; i < samples_.size(); ++i)
      if (int(i % size_t(opt_.shard_count)) == opt_.shard_index) mine.push_back(samples_[i]);
    samples_.swap(mine);
  }
  if (samples_.empty())
    throw std::runtime_error(opt_.root + ": no samples in the selected split" +
                             (opt_.clean_list.empty() ? "" : " and clean list " + opt_.clean_list));
  consumer_state_.rng.seed(opt_.seed);
}

FaceScapeDataset::~FaceScapeDataset() { stop_producer(); }

std::string FaceScapeDataset::dpmap_path(const std::string& id, const std::string& exp) const {
  return (fs::path(opt_.root) / id / "dpmap" / (exp + ".png")).string();
}
std::string FaceScapeDataset::line_path(const std::string& id, const std::string& exp) const {
  return (fs::path(opt_.root) / id / opt_.line_dir / (exp + ".png")).string();
}

std::vector<float> FaceScapeDataset::item(const std::string& id, const std::string& exp) {
  const std::string dp = dpmap_path(id, exp);
  {
    std::lock_guard<std::mutex> lk(cache_mu_);
    const auto it = cache_.find(dp);
    if (it != cache_.end()) return *it->second;
  }
  const std::string lp = line_path(id, exp);
  require_file(lp);
  const cv::Mat xs = distance_field(read_line_map(lp), 256);
  const cv::Mat xd = read_dpmap_png(dp, 256);
  auto v = std::make_shared<std::vector<float>>(size_t(kItemFloats));
  std::copy(xs.ptr<float>(0), xs.ptr<float>(0) + 65536, v->begin());
  std::copy(xd.ptr<float>(0), xd.ptr<float>(0) + 65536, v->begin() + 65536);
  std::lock_guard<std::mutex> lk(cache_mu_);
  const size_t bytes = v->size() * sizeof(float);
  if (cache_bytes_ + bytes <= (opt_.cache_limit_mb << 20)) {
    cache_.emplace(dp, v);
    cache_bytes_ += bytes;
  }
  return *v;
}

size_t FaceScapeDataset::cached_items() const {
  std::lock_guard<std::mutex> lk(cache_mu_);
  return cache_.size();
}

void FaceScapeDataset::flip_item(std::vector<float>& t) {
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < 256; ++r) {
      float* row = t.data() + size_t(c) * 65536 + size_t(r) * 256;
      std::reverse(row, row + 256);
    }
}

size_t FaceScapeDataset::next_index(SamplerState& s) {
  const size_t n = samples_.size();
  if (s.perm.empty() || s.cursor >= s.perm.size()) {
    s.epoch_seed = s.rng();
    s.perm.resize(n);
    std::iota(s.perm.begin(), s.perm.end(), 0u);
    std::mt19937_64 shuffler(s.epoch_seed);
    std::shuffle(s.perm.begin(), s.perm.end(), shuffler);
    s.cursor = 0;
  }
  return s.perm[s.cursor++];
}

Batch FaceScapeDataset::make_batch(SamplerState& s) {
  const int P = opt_.pairs_per_batch;
  const size_t n = samples_.size();
  const bool train = opt_.split != Split::Test;
  // drop_last: a batch never straddles two epochs (when the epoch is large enough).
  if (!s.perm.empty() && n >= size_t(P) && s.cursor + size_t(P) > s.perm.size()) s.cursor = s.perm.size();
  Batch b;
  b.pairs = P;
  b.real.resize(size_t(2 * P) * kItemFloats);
  b.real_swap.resize(b.real.size());
  b.label.resize(size_t(2 * P) * kLabelDim);
  b.ids.resize(size_t(2 * P));
  b.exps = b.swap_ids = b.swap_exps = b.ids;
  b.flipped.resize(size_t(P));
  for (int p = 0; p < P; ++p) {
    size_t ia = next_index(s);
    Sample A, B;
    for (int tries = 0;; ++tries) {
      if (tries > 1000) throw std::runtime_error(opt_.root + ": cannot find a pair whose swapped files exist");
      A = samples_[ia];
      if (train) {
        const size_t ib = n > 1 ? std::uniform_int_distribution<size_t>(0, n - 2)(s.rng) : 0;
        B = samples_[ib];
      } else {
        B = {A.id, "1_neutral", dpmap_path(A.id, "1_neutral"), line_path(A.id, "1_neutral")};
      }
      // Swapped paths: replace the expression in the file name only (spec §9.3).
      const bool ok = exists_file(B.dpmap_path) && exists_file(B.line_path) &&
                      exists_file(dpmap_path(B.id, A.exp)) && exists_file(line_path(B.id, A.exp)) &&
                      exists_file(dpmap_path(A.id, B.exp)) && exists_file(line_path(A.id, B.exp));
      if (ok) break;
      ia = std::uniform_int_distribution<size_t>(0, n - 1)(s.rng);
    }
    const bool flip = train && opt_.flip && std::bernoulli_distribution(0.5)(s.rng);
    const float age_a = ages_.normalized_age(A.id, s.rng);
    const float age_b = ages_.normalized_age(B.id, s.rng);
    std::vector<float> ta = item(A.id, A.exp), tb = item(B.id, B.exp);
    std::vector<float> tba = item(B.id, A.exp), tab = item(A.id, B.exp);
    if (flip)
      for (auto* t : {&ta, &tb, &tba, &tab}) flip_item(*t);
    const std::string ea = flip ? mirrored_expression(A.exp) : A.exp;
    const std::string eb = flip ? mirrored_expression(B.exp) : B.exp;
    const size_t r0 = size_t(2 * p), r1 = r0 + 1;
    std::copy(ta.begin(), ta.end(), b.real.begin() + long(r0 * kItemFloats));
    std::copy(tb.begin(), tb.end(), b.real.begin() + long(r1 * kItemFloats));
    std::copy(tba.begin(), tba.end(), b.real_swap.begin() + long(r0 * kItemFloats));
    std::copy(tab.begin(), tab.end(), b.real_swap.begin() + long(r1 * kItemFloats));
    const auto la = make_label(expression_index(ea), age_a), lb = make_label(expression_index(eb), age_b);
    std::copy(la.begin(), la.end(), b.label.begin() + long(r0 * kLabelDim));
    std::copy(lb.begin(), lb.end(), b.label.begin() + long(r1 * kLabelDim));
    b.ids[r0] = A.id, b.exps[r0] = ea, b.ids[r1] = B.id, b.exps[r1] = eb;
    b.swap_ids[r0] = B.id, b.swap_exps[r0] = ea, b.swap_ids[r1] = A.id, b.swap_exps[r1] = eb;
    b.flipped[size_t(p)] = flip;
  }
  b.rng_state_after = serialize(s);
  return b;
}

std::string FaceScapeDataset::serialize(const SamplerState& s) {
  std::ostringstream o;
  o << "semm-dataset-rng v1 " << (s.perm.empty() ? 0 : 1) << ' ' << s.epoch_seed << ' ' << s.cursor << ' ' << s.rng;
  return o.str();
}

FaceScapeDataset::SamplerState FaceScapeDataset::deserialize(const std::string& text, size_t n) {
  std::istringstream in(text);
  std::string magic, ver;
  int has_epoch = 0;
  SamplerState s;
  in >> magic >> ver >> has_epoch >> s.epoch_seed >> s.cursor >> s.rng;
  if (!in || magic != "semm-dataset-rng" || ver != "v1" || s.cursor > n)
    throw std::invalid_argument("FaceScapeDataset::set_rng_state: not a state string of this dataset");
  if (has_epoch) {  // the permutation is a function of the epoch seed
    s.perm.resize(n);
    std::iota(s.perm.begin(), s.perm.end(), 0u);
    std::mt19937_64 shuffler(s.epoch_seed);
    std::shuffle(s.perm.begin(), s.perm.end(), shuffler);
  }
  return s;
}

std::string FaceScapeDataset::rng_state() const { return serialize(consumer_state_); }

void FaceScapeDataset::set_rng_state(const std::string& state) {
  SamplerState s = deserialize(state, samples_.size());
  stop_producer();
  consumer_state_ = std::move(s);
}

void FaceScapeDataset::start_producer() {
  producer_state_ = consumer_state_;
  stop_ = false;
  producer_error_.clear();
  producer_ = std::thread([this] {
    try {
      for (;;) {
        {
          std::unique_lock<std::mutex> lk(q_mu_);
          q_cv_.wait(lk, [&] { return stop_ || int(queue_.size()) < opt_.prefetch; });
          if (stop_) return;
        }
        Batch b = make_batch(producer_state_);
        std::lock_guard<std::mutex> lk(q_mu_);
        if (stop_) return;
        queue_.push_back(std::move(b));
        q_cv_.notify_all();
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lk(q_mu_);
      producer_error_ = e.what();
      q_cv_.notify_all();
    }
  });
}

void FaceScapeDataset::stop_producer() {
  {
    std::lock_guard<std::mutex> lk(q_mu_);
    stop_ = true;
    q_cv_.notify_all();
  }
  if (producer_.joinable()) producer_.join();
  queue_.clear();
  producer_error_.clear();
}

Batch FaceScapeDataset::next_batch() {
  if (opt_.prefetch <= 0) {
    Batch b = make_batch(consumer_state_);
    return b;
  }
  if (!producer_.joinable()) start_producer();
  Batch b;
  {
    std::unique_lock<std::mutex> lk(q_mu_);
    q_cv_.wait(lk, [&] { return !queue_.empty() || !producer_error_.empty(); });
    if (queue_.empty()) {
      const std::string err = producer_error_;
      lk.unlock();
      stop_producer();
      throw std::runtime_error(err);
    }
    b = std::move(queue_.front());
    queue_.pop_front();
    q_cv_.notify_all();
  }
  consumer_state_ = deserialize(b.rng_state_after, samples_.size());
  return b;
}

}  // namespace semm::prep
