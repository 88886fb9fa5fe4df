// Expressions and ages, line extraction and metrics, the synthetic generator and the loader.
#include "preprocess/dataset.h"
#include "preprocess/distance_field.h"
#include "preprocess/expressions.h"
#include "preprocess/line_extract.h"
#include "preprocess/line_metrics.h"
#include "preprocess/map_io.h"
#include "preprocess/synthetic.h"
#include "test_util.h"

#include <doctest/doctest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <set>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace semm::prep;

namespace {

struct TempDir : semm::test::TempDir {
  TempDir() : semm::test::TempDir("semm_prep_data") {}
};

std::string sample_root() { return semm::test::shared_dir() + "/data/facescape_sample"; }

std::vector<float> mirrored(std::vector<float> t) {
  for (size_t row = 0; row < t.size() / 256; ++row) std::reverse(t.begin() + long(row * 256), t.begin() + long(row * 256 + 256));
  return t;
}

std::vector<float> slice(const std::vector<float>& v, size_t row, size_t n) {
  return {v.begin() + long(row * n), v.begin() + long((row + 1) * n)};
}

// One synthetic dataset shared by the loader tests (3 ids x 20, ~1 s).
const std::string& synthetic_root() {
  static TempDir dir;
  static bool made = false;
  if (!made) write_synthetic_dataset(dir.str(), 3, 11), made = true;
  return dir.path.native();
}

}  // namespace

TEST_CASE("expression table (spec 9.6)") {
  CHECK(expression_names()[0] == "1_neutral");
  CHECK(expression_names()[19] == "20_brow_lower");
  CHECK(expression_index("16_grin") == 15);
  CHECK_THROWS_WITH_AS(expression_index("21_wink"), doctest::Contains("21_wink"), std::invalid_argument);
  CHECK(mirrored_expression("5_jaw_left") == "6_jaw_right");
  CHECK(mirrored_expression("6_jaw_right") == "5_jaw_left");
  CHECK(mirrored_expression("8_mouth_left") == "9_mouth_right");
  CHECK(mirrored_expression("9_mouth_right") == "8_mouth_left");
  CHECK(mirrored_expression("2_smile") == "2_smile");
  const auto& idx = detail_bs_indices();
  CHECK(idx.size() == 29);
  CHECK(idx[0] == 0);
  CHECK(idx[28] == 50);
  // Every non-zero 51-d entry is a kept column, and the rows are unique.
  std::set<std::vector<float>> rows;
  for (int e = 0; e < kNumExpressions; ++e) {
    const auto& r = blendshape_row51(e);
    for (int j = 0; j < kNumBlendshapes; ++j)
      if (r[size_t(j)] != 0) CHECK(std::find(idx.begin(), idx.end(), j) != idx.end());
    const auto r29 = blendshape_row29(e);
    rows.insert(std::vector<float>(r29.begin(), r29.end()));
  }
  CHECK(rows.size() == 20);
  // Spot checks against the spec's 29-d column of the table.
  const auto grin = blendshape_row29(expression_index("16_grin"));
  CHECK(grin[15] == 0.5f);
  CHECK(grin[16] == 0.5f);
  CHECK(grin[25] == 1.0f);
  CHECK(grin[27] == 1.0f);
  CHECK(grin[28] == 1.0f);
  const auto brow = blendshape_row29(expression_index("19_brow_raiser"));
  CHECK(brow[2] == 0.8f);
  CHECK(brow[8] == 0.4f);
  const auto roll = blendshape_row29(expression_index("15_lip_roll"));
  CHECK(roll[9] == 0.23f);
  CHECK(roll[13] == 0.8f);
  CHECK(roll[14] == 0.6f);
  const auto sad = blendshape_row51(expression_index("14_sadness"));
  CHECK(sad[36] == 0.8f);
  CHECK(sad[14] == 0.5f);
  float neutral_sum = 0;
  for (float v : blendshape_row29(0)) neutral_sum += v;
  CHECK(neutral_sum == 0.0f);
}

TEST_CASE("ages: info list and normalisation") {
  SEMM_REQUIRE_SHARED("info_list_v1.3.txt");
  const AgeTable t = AgeTable::load(semm::test::shared_dir() + "/data/predef/info_list_v1.3.txt");
  CHECK(t.size() == 938);
  CHECK(t.age("212") == 23);
  CHECK(t.age("884") == -1);  // "-" in the file
  std::mt19937_64 rng(5);
  double sum = 0, sum_u = 0;
  float lo = 1e9f, hi = -1e9f;
  for (int i = 0; i < 4000; ++i) {
    const float a = t.normalized_age("212", rng);
    sum += a, lo = std::min(lo, a), hi = std::max(hi, a);
    const float u = t.normalized_age("884", rng);
    CHECK((u >= 0.0f && u <= 1.0f));
    sum_u += u;
  }
  CHECK(sum / 4000 == doctest::Approx((23.0 - 16.0) / 52.0).epsilon(0.02));
  CHECK(lo > (23.0 - 16.0 - 5.0) / 52.0);  // jitter σ = 1 year
  CHECK(hi < (23.0 - 16.0 + 5.0) / 52.0);
  CHECK(hi - lo > 4.0 / 52.0);
  CHECK(sum_u / 4000 == doctest::Approx(0.5).epsilon(0.05));
  TempDir d;
  { std::ofstream(d.path / "bad.txt") << "1 m 20\n2 f old\n"; }
  CHECK_THROWS_WITH((void)AgeTable::load((d.path / "bad.txt").string()), doctest::Contains("bad.txt:2"));
}

TEST_CASE("line metrics") {
  cv::Mat a = cv::Mat::zeros(64, 64, CV_8UC1), b = a.clone();
  cv::line(a, {5, 20}, {60, 20}, cv::Scalar(255), 1);
  cv::line(b, {5, 21}, {60, 21}, cv::Scalar(255), 1);
  const LineMatchCounts same = compare_lines(a, a), shifted = compare_lines(a, b);
  CHECK(same.f1(0) == 1.0);
  CHECK(same.df_error() == 0.0);
  CHECK(shifted.f1(0) == 0.0);
  CHECK(shifted.f1(1) == 1.0);
  CHECK(shifted.precision(2) == 1.0);
  // one pixel off in t: 1/H/0.05 on most pixels within reach
  CHECK(shifted.df_error() > 0.0);
  CHECK(shifted.df_error() < 1.0 / 64 / 0.05);
  LineMatchCounts sum = same;
  sum += shifted;
  CHECK(sum.maps == 2);
  CHECK(sum.f1(0) == doctest::Approx(0.5));
}

TEST_CASE("synthetic maps: deterministic, expression- and age-driven, real-like statistics") {
  const auto who = synthetic_identity(0, 42);
  CHECK(who.id == "1");
  CHECK((who.age >= 16 && who.age <= 69));
  const SyntheticMap a = make_synthetic_map(who, 0), a2 = make_synthetic_map(who, 0);
  CHECK(cv::norm(a.x, a2.x, cv::NORM_INF) == 0.0);
  CHECK(cv::countNonZero(a.lines != a2.lines) == 0);
  CHECK(cv::norm(a.x, make_synthetic_map(synthetic_identity(0, 43), 0).x, cv::NORM_INF) > 0.0);
  // x is exactly representable in a 16-bit PNG
  int off = 0;
  for (int k = 0; k < 65536; ++k) off += decode_dpmap_value(encode_dpmap_value(a.x.at<float>(k))) != a.x.at<float>(k);
  CHECK(off == 0);
  // Valley energy (negative x) in a region, neutral vs an expression.
  auto valley = [](const cv::Mat& x, cv::Rect r) { return -cv::sum(cv::min(x(r), 0.0f))[0]; };
  const cv::Rect forehead(60, 20, 136, 46), glabella(112, 56, 32, 32), lips(100, 160, 56, 40);
  const cv::Rect left_fold(80, 150, 26, 44), right_fold(150, 150, 26, 44);
  double up = 0, neutral_fh = 0, down = 0, neutral_gl = 0, pucker = 0, neutral_lip = 0, lf = 0, rf = 0;
  for (int i = 0; i < 4; ++i) {
    const auto w = synthetic_identity(i, 42);
    const cv::Mat n = make_synthetic_map(w, 0).x;
    neutral_fh += valley(n, forehead), neutral_gl += valley(n, glabella), neutral_lip += valley(n, lips);
    up += valley(make_synthetic_map(w, expression_index("19_brow_raiser")).x, forehead);
    down += valley(make_synthetic_map(w, expression_index("20_brow_lower")).x, glabella);
    pucker += valley(make_synthetic_map(w, expression_index("12_lip_puckerer")).x, lips);
    const cv::Mat jl = make_synthetic_map(w, expression_index("5_jaw_left")).x;
    lf += valley(jl, left_fold), rf += valley(jl, right_fold);
  }
  CHECK(up > 1.3 * neutral_fh);
  CHECK(down > 1.3 * neutral_gl);
  CHECK(pucker > 1.1 * neutral_lip);
  CHECK(lf > 1.1 * rf);
  // Statistics near the real sample (x_d std 0.060, x_s mean -0.041 / std 0.039, ~10 % lines).
  double var = 0, xs_mean = 0, frac = 0;
  for (int e = 0; e < kNumExpressions; e += 4) {
    const SyntheticMap m = make_synthetic_map(synthetic_identity(1, 42), e);
    cv::Scalar mu, sd;
    cv::meanStdDev(m.x, mu, sd);
    var += sd[0] * sd[0];
    xs_mean += cv::mean(distance_field(m.lines))[0];
    frac += cv::countNonZero(m.lines) / 65536.0;
  }
  CHECK(std::sqrt(var / 5) == doctest::Approx(0.060).epsilon(0.3));
  CHECK(xs_mean / 5 == doctest::Approx(-0.041).epsilon(0.35));
  CHECK(frac / 5 == doctest::Approx(0.10).epsilon(0.4));
}

TEST_CASE("line extractor on synthetic maps against their ground truth") {
  LineMatchCounts ours, base;
  for (int e = 0; e < kNumExpressions; e += 2) {
    const SyntheticMap m = make_synthetic_map(synthetic_identity(2, 5), e);
    ours += compare_lines(extract_lines(m.x), m.lines);
    base += compare_lines(threshold_lines(m.x), m.lines);
  }
  MESSAGE("synthetic F1@1 ours " << ours.f1(1) << " baseline " << base.f1(1) << ", DF error " << ours.df_error());
  CHECK(ours.f1(1) > 0.80);  // measured 0.835 here, 0.83 on 8 ids x 20
  CHECK(ours.f1(1) > base.f1(1) + 0.1);
  CHECK(ours.df_error() < 0.13);
  // a flat map has no lines
  CHECK(cv::countNonZero(extract_lines(cv::Mat::zeros(256, 256, CV_32FC1))) == 0);
}

TEST_CASE("line extractor and baseline on the real sample (held-out identities)") {
  SEMM_REQUIRE_SHARED("line extraction on facescape_sample");
  LineMatchCounts ours, base;
  for (const char* id : {"340", "395", "527"})
    for (int e = 0; e < kNumExpressions; e += 2) {
      const std::string name = expression_names()[size_t(e)] + ".png";
      const cv::Mat x = read_dpmap(sample_root() + "/" + id + "/dpmap/" + name);
      const cv::Mat ref = read_line_map(sample_root() + "/" + id + "/mask_simp_v6/" + name);
      ours += compare_lines(extract_lines(x), ref);
      base += compare_lines(threshold_lines(x, 1.0f), ref);
    }
  // The issue quotes F1@1 ≈ 0.82 and DF error 0.22 for this baseline.
  CHECK(base.f1(1) == doctest::Approx(0.81).epsilon(0.04));
  CHECK(base.df_error() == doctest::Approx(0.22).epsilon(0.15));
  // Ours (eval_lines on all 60 held-out maps: F1@1 0.886, DF 0.072).
  CHECK(ours.f1(1) > 0.86);
  CHECK(ours.df_error() < 0.08);
}

TEST_CASE("loader on the FaceScape sample: split, clean list, determinism, flips, labels") {
  SEMM_REQUIRE_SHARED("loader on facescape_sample");
  DatasetOptions o;
  o.root = sample_root();
  o.info_list = semm::test::shared_dir() + "/data/predef/info_list_v1.3.txt";
  o.pairs_per_batch = 4;
  o.seed = 9;
  {
    FaceScapeDataset train(o);
    CHECK(train.size() == 120);  // 6 train ids x 20
    CHECK(train.samples().front().id == "122");
    CHECK(train.samples().front().exp == "1_neutral");
    CHECK(train.samples()[1].exp == "2_smile");  // natural order
    CHECK(train.samples().back().exp == "20_brow_lower");
    DatasetOptions c = o;
    c.clean_list = semm::test::shared_dir() + "/data/predef/clean_data.txt";
    CHECK(FaceScapeDataset(c).size() == 100);  // 122 is not in the clean list
    DatasetOptions t = o;
    t.split = Split::Test;
    FaceScapeDataset test(t);
    CHECK(test.size() == 20);
    const Batch tb = test.next_batch();
    for (int p = 0; p < 4; ++p) {
      CHECK(tb.ids[size_t(2 * p)] == "340");
      CHECK(tb.exps[size_t(2 * p + 1)] == "1_neutral");  // test partner = own neutral
      CHECK(tb.flipped[size_t(p)] == 0);
    }
  }
  FaceScapeDataset ds(o);
  DatasetOptions o2 = o;
  o2.prefetch = 0;
  FaceScapeDataset same(o2);
  const Sample last = ds.samples().back();
  int flips = 0, mirrored_lr = 0, last_as_a = 0;
  std::string state_after_3;
  Batch b4;
  for (int i = 0; i < 30; ++i) {
    const Batch b = ds.next_batch(), c = same.next_batch();
    REQUIRE(b.ids == c.ids);
    REQUIRE(b.exps == c.exps);
    REQUIRE(b.real == c.real);
    REQUIRE(b.label == c.label);
    if (i == 2) state_after_3 = ds.rng_state();
    if (i == 3) b4 = b;
    for (int p = 0; p < b.pairs; ++p) {
      const size_t ra = size_t(2 * p), rb = ra + 1;
      // partner uniform over 0..N-2: the last sample is never a partner
      CHECK_FALSE((b.ids[rb] == last.id && b.exps[rb] == last.exp));
      last_as_a += b.ids[ra] == last.id && b.exps[ra] == last.exp;
      // swap rows: B's identity with A's expression, A's identity with B's expression
      CHECK(b.swap_ids[ra] == b.ids[rb]);
      CHECK(b.swap_exps[ra] == b.exps[ra]);
      CHECK(b.swap_ids[rb] == b.ids[ra]);
      for (size_t r : {ra, rb}) {
        const auto row = blendshape_row29(expression_index(b.exps[r]));
        const auto lab = slice(b.label, r, kLabelDim);
        CHECK(std::equal(row.begin(), row.end(), lab.begin()));
        CHECK((lab[29] > -0.2f && lab[29] < 0.5f));  // sample ages 22..35 (+ jitter)
      }
      // tensors equal the (mirrored) items, names mirrored on flips
      const bool f = b.flipped[size_t(p)];
      flips += f;
      const std::string stored_exp = f ? mirrored_expression(b.exps[ra]) : b.exps[ra];
      mirrored_lr += f && stored_exp != b.exps[ra];
      const auto item = ds.item(b.ids[ra], stored_exp);
      CHECK((slice(b.real, ra, kItemFloats) == (f ? mirrored(item) : item)));
      const auto swap_item = ds.item(b.swap_ids[ra], stored_exp);
      CHECK((slice(b.real_swap, ra, kItemFloats) == (f ? mirrored(swap_item) : swap_item)));
    }
  }
  CHECK(flips > 30);
  CHECK(flips < 90);
  CHECK(mirrored_lr > 0);
  CHECK(ds.cached_items() == 120);
  // exact resume from a saved state, in a fresh loader
  FaceScapeDataset resumed(o);
  resumed.set_rng_state(state_after_3);
  const Batch r4 = resumed.next_batch();
  CHECK(r4.ids == b4.ids);
  CHECK(r4.exps == b4.exps);
  CHECK(r4.label == b4.label);
  CHECK(r4.real == b4.real);
  CHECK_THROWS_AS(resumed.set_rng_state("garbage"), std::invalid_argument);
  // another seed gives another order
  DatasetOptions o3 = o;
  o3.seed = 10;
  FaceScapeDataset other(o3);
  CHECK(other.next_batch().ids != FaceScapeDataset(o).next_batch().ids);
}

TEST_CASE("loader on a synthetic dataset: ages, missing swaps, errors naming files") {
  const std::string root = synthetic_root();
  DatasetOptions o;
  o.root = root;
  o.split = Split::All;
  o.pairs_per_batch = 3;
  o.seed = 1;
  {
    FaceScapeDataset ds(o);
    CHECK(ds.size() == 60);
    CHECK(ds.ages().size() == 3);  // <root>/info_list.txt picked up
    const Batch b = ds.next_batch();
    CHECK(b.real.size() == size_t(6) * 2 * 65536);
    CHECK(b.label.size() == size_t(6) * 30);
    for (size_t r = 0; r < 6; ++r) {
      const int age = ds.ages().age(b.ids[r]);
      CHECK(std::abs(b.label[r * 30 + 29] - (age - 16) / 52.0) < 5.0 / 52);
    }
    // channel 0 is a distance field in [-0.1, 0], channel 1 the displacement
    const auto it = ds.item("1", "2_smile");
    CHECK(*std::min_element(it.begin(), it.begin() + 65536) == doctest::Approx(-0.1f));
    CHECK(*std::max_element(it.begin(), it.begin() + 65536) <= 0.0f);
  }
  // A missing expression of one identity: never a sample, never used as a swap.
  TempDir d;
  fs::copy(root, d.path, fs::copy_options::recursive);
  fs::remove(d.path / "2" / "dpmap" / "3_mouth_stretch.png");
  fs::remove(d.path / "2" / "mask_simp_v6" / "3_mouth_stretch.png");
  o.root = d.str();
  {
    FaceScapeDataset ds(o);
    CHECK(ds.size() == 59);
    for (int i = 0; i < 20; ++i) {
      const Batch b = ds.next_batch();
      for (size_t r = 0; r < 6; ++r) {
        const std::string e = b.flipped[r / 2] ? mirrored_expression(b.swap_exps[r]) : b.swap_exps[r];
        CHECK(fs::exists(ds.dpmap_path(b.swap_ids[r], e)));
      }
    }
  }
  // Errors name the offending path.
  fs::remove(d.path / "1" / "dpmap" / "4_anger.png");
  CHECK_THROWS_WITH(FaceScapeDataset{o}, doctest::Contains((d.path / "1" / "mask_simp_v6" / "4_anger.png").c_str()));
  fs::remove(d.path / "1" / "mask_simp_v6" / "4_anger.png");
  fs::copy_file(d.path / "1" / "dpmap" / "2_smile.png", d.path / "1" / "dpmap" / "21_wink.png");
  CHECK_THROWS_WITH(FaceScapeDataset{o}, doctest::Contains("21_wink.png"));
  fs::remove(d.path / "1" / "dpmap" / "21_wink.png");
  { std::ofstream(d.path / "1" / "dpmap" / "2_smile.png", std::ios::trunc) << "corrupt"; }
  FaceScapeDataset ds(o);
  CHECK_THROWS_WITH(ds.item("1", "2_smile"), doctest::Contains((d.path / "1" / "dpmap" / "2_smile.png").c_str()));
  o.root = (d.path / "nope").string();
  CHECK_THROWS_WITH(FaceScapeDataset{o}, doctest::Contains("nope"));
}
