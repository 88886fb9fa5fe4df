// semm-editor: interactive wrinkle-line, expression and age editing (spec §11.8) in an OpenCV
// HighGUI window. The shaded result is shown with the wrinkle lines over it; left mouse draws
// lines, right mouse erases, the result regenerates when a stroke ends. A second window holds
// trackbars for the 20 key expressions' intensities and the age.
//
//   semm-editor MAP --checkpoint CKPT --out DIR [--lines L] [--mask auto|none|F] [--noise N]
//               [--noise-seed S] [--device SPEC] [--ready-file F]
//   keys: [ ] brush size, u undo, c clear (back to the loaded lines), s save, q / Esc quit
//   s writes DIR/dpmap_NNN.png (16-bit), DIR/seg_NNN.png (255 = line), DIR/render_NNN.png.
//
// Helper mode for tests: semm-editor --make-test-checkpoint OUT.safetensors [--seed S] writes a
// random-weights small-config checkpoint; --make-test-map OUT.png a synthetic 16-bit map.
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "host/autograd.h"
#include "host/runtime.h"
#include "preprocess/map_io.h"
#include "preprocess/synthetic.h"
#include "semm/editing.h"
#include "semm/expressions.h"
#include "semm/render.h"

namespace {

using namespace semm;
const char* kWin = "semm-editor";
const char* kControls = "semm-editor controls";
constexpr int kCanvas = 512;  // the original's sketch canvas: 2x the map
constexpr int kMaxAge = 68 - 15;  // age trackbar k -> 15 + k years (16..68), 0 = off

struct State {
  const Model* model = nullptr;
  edit::PreparedInput input;       // original displacement (the network always sees it, §11.8)
  cv::Mat initial_canvas, canvas;  // CV_8UC1 512², 255 = line
  std::vector<cv::Mat> undo;
  Latent z;                        // latent of the current lines
  edit::DecodedMap result;
  int intensity[kNumExpressions] = {};
  int age = 0;  // 0 = no age edit, k = 15 + k years
  int draw_size = 4, erase_size = 8;
  bool drawing = false, erasing = false, lines_dirty = false, edit_dirty = false;
  cv::Point last;
};

cv::Mat canvas_to_lines(const cv::Mat& canvas) {  // sketch2seg: INTER_NEAREST to 256
  cv::Mat l;
  cv::resize(canvas, l, cv::Size(prep::kMapSize, prep::kMapSize), 0, 0, cv::INTER_NEAREST);
  return l;
}
cv::Mat lines_to_canvas(const cv::Mat& lines) {  // seg2sketch: nearest to 512
  cv::Mat c;
  cv::resize(lines, c, cv::Size(kCanvas, kCanvas), 0, 0, cv::INTER_NEAREST);
  return c;
}

edit::LatentEdit current_edit(const State& s) {
  edit::LatentEdit e;
  std::vector<float> w(kNumBlendshapes, 0.f);
  bool any = false;
  for (int k = 0; k < kNumExpressions; ++k)
    if (s.intensity[k] > 0) {
      auto row = expression_weights51(k);
      for (int i = 0; i < kNumBlendshapes; ++i) w[size_t(i)] += row[size_t(i)] * float(s.intensity[k]) / 100.f;
      any = true;
    }
  if (any) e.weights = w;
  if (s.age > 0) e.age_years = float(15 + s.age);
  return e;
}

void encode_lines(State& s) {
  s.z = edit::encode(*s.model, {edit::with_lines(s.input, canvas_to_lines(s.canvas))});
}
void regenerate(State& s) {
  s.result = edit::decode(*s.model, edit::apply_edit(*s.model, s.z, current_edit(s)))[0];
}

void show(const State& s) {
  render::RenderOptions ro;
  ro.upscale = 2;
  cv::Mat pic = render::overlay_lines(render::render_shaded(s.result.disp, ro), s.canvas, {40, 40, 230}, 0.45);
  cv::putText(pic, "draw " + std::to_string(s.draw_size) + "  erase " + std::to_string(s.erase_size), {8, kCanvas - 10},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, {255, 255, 255}, 1, cv::LINE_AA);
  cv::imshow(kWin, pic);
}

void show(const State& s);
void on_mouse(int event, int x, int y, int, void* p) {
  State& s = *static_cast<State*>(p);
  const cv::Point pt(std::clamp(x, 0, kCanvas - 1), std::clamp(y, 0, kCanvas - 1));
  if (event == cv::EVENT_LBUTTONDOWN || event == cv::EVENT_RBUTTONDOWN) {
    s.undo.push_back(s.canvas.clone());
    s.drawing = event == cv::EVENT_LBUTTONDOWN;
    s.erasing = !s.drawing;
    s.last = pt;
  }
  if ((s.drawing || s.erasing) && (event == cv::EVENT_MOUSEMOVE || event == cv::EVENT_LBUTTONDOWN ||
                                   event == cv::EVENT_RBUTTONDOWN || event == cv::EVENT_LBUTTONUP ||
                                   event == cv::EVENT_RBUTTONUP)) {
    // cv2.line on the canvas, LINE_8, as the original's InputGraphicsScene
    cv::line(s.canvas, s.last, pt, s.drawing ? 255 : 0, s.drawing ? s.draw_size : s.erase_size, cv::LINE_8);
    s.last = pt;
    show(s);
  }
  if ((event == cv::EVENT_LBUTTONUP && s.drawing) || (event == cv::EVENT_RBUTTONUP && s.erasing)) {
    s.drawing = s.erasing = false;
    s.lines_dirty = true;  // regenerate when the stroke ends
  }
}

const char* kAgeBar = "age (0=off, 15+k y)";
void on_trackbar(int, void* p) {  // reads every bar (the value-pointer API is deprecated)
  State& s = *static_cast<State*>(p);
  for (int k = 0; k < kNumExpressions; ++k) s.intensity[k] = cv::getTrackbarPos(expression_names()[size_t(k)], kControls);
  s.age = cv::getTrackbarPos(kAgeBar, kControls);
  s.edit_dirty = true;
}

void save(const State& s, const std::string& dir, int n) {
  char id[16];
  std::snprintf(id, sizeof id, "%03d", n);
  const std::string base = (std::filesystem::path(dir) / "").string();
  // render and lines first: the 16-bit map is the file a watcher waits for
  cv::imwrite(base + ".render_" + id + ".png", render::render_shaded(s.result.disp));
  std::filesystem::rename(base + ".render_" + id + ".png", base + "render_" + id + ".png");
  prep::write_line_map(base + "seg_" + id + ".png", canvas_to_lines(s.canvas));
  prep::write_dpmap_png(base + "dpmap_" + id + ".png", s.result.disp);
  std::printf("saved %sdpmap_%s.png, seg_%s.png, render_%s.png\n", base.c_str(), id, id, id);
  std::fflush(stdout);
}

int helper_mode(int argc, char** argv) {
  std::string ckpt, map;
  uint64_t seed = 1;
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--make-test-checkpoint") ckpt = argv[++i];
    else if (a == "--make-test-map") map = argv[++i];
    else if (a == "--seed") seed = std::stoull(argv[++i]);
  }
  if (!ckpt.empty()) {
    Model m(SemmConfig::small(), seed);
    for (auto& [n, t] : m.params())  // fresh noise strengths are 0: make the noise path matter
      if (n.find("noise.weight") != std::string::npos) t.copy_from_host(std::vector<float>{0.3f}.data());
    m.save(ckpt);
  }
  if (!map.empty()) prep::write_dpmap_png(map, prep::make_synthetic_map(prep::synthetic_identity(0, seed), 0).x);
  return 0;
}

const char* kUsage =
    "usage: semm-editor MAP --checkpoint CKPT --out DIR [--lines L] [--mask auto|none|FILE] [--noise N]\n"
    "                   [--noise-seed S] [--device SPEC] [--ready-file F]\n"
    "  left mouse: draw wrinkle lines; right mouse: erase; the result regenerates when a stroke ends\n"
    "  trackbars (controls window): the 20 key expressions' intensity (%), age (0 = off, k = 15+k years)\n"
    "  keys: [ ] brush size, u undo, c clear, s save to DIR (dpmap_NNN.png, seg_NNN.png, render_NNN.png), q quit\n"
    "  semm-editor --make-test-checkpoint OUT.safetensors | --make-test-map OUT.png [--seed S]  (test helpers)\n";

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") return std::printf("%s", kUsage), 0;
    if (a == "--make-test-checkpoint" || a == "--make-test-map") return helper_mode(argc, argv);
  }
  try {
    std::string map, out, device, ready;
    edit::InputOptions in;
    edit::ModelOptions mo;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument("missing value after " + a);
        return argv[++i];
      };
      if (a == "--checkpoint") mo.checkpoint = value();
      else if (a == "--noise") mo.noise = value();
      else if (a == "--noise-seed") mo.noise_seed = std::stoull(value());
      else if (a == "--lines") in.lines = value();
      else if (a == "--mask") in.mask = value();
      else if (a == "--out") out = value();
      else if (a == "--device") device = value();
      else if (a == "--ready-file") ready = value();
      else if (a.rfind("-", 0) == 0) throw std::invalid_argument("unknown option " + a);
      else map = a;
    }
    if (map.empty() || out.empty()) throw std::invalid_argument("expected a map and --out DIR (see --help)");
    std::filesystem::create_directories(out);
    if (!device.empty()) Runtime::init(device);
    NoGrad ng;
    Model model = edit::load_model(mo);
    State s;
    s.model = &model;
    s.input = edit::prepare_input(map, in);
    // Load (spec §11.8): reconstruct with the extracted lines, then restart the canvas from the
    // reconstruction's own lines and regenerate; the original displacement stays the input.
    s.canvas = lines_to_canvas(s.input.lines);
    encode_lines(s);
    regenerate(s);
    if (in.lines.empty()) {
      s.canvas = lines_to_canvas(prep::extract_lines(s.result.disp, in.extract));
      encode_lines(s);
      regenerate(s);
    }
    s.initial_canvas = s.canvas.clone();

    cv::namedWindow(kWin, cv::WINDOW_AUTOSIZE | cv::WINDOW_GUI_NORMAL);  // no Qt toolbar over the image
    cv::namedWindow(kControls, cv::WINDOW_NORMAL);
    cv::moveWindow(kWin, 0, 0);
    cv::moveWindow(kControls, kCanvas + 20, 0);  // side by side (no window manager places them under Xvfb)
    cv::setMouseCallback(kWin, on_mouse, &s);
    for (int k = 0; k < kNumExpressions; ++k)
      cv::createTrackbar(expression_names()[size_t(k)], kControls, nullptr, 100, on_trackbar, &s);
    cv::createTrackbar(kAgeBar, kControls, nullptr, kMaxAge, on_trackbar, &s);
    show(s);
    cv::waitKey(50);
    if (!ready.empty()) {  // the image's screen rectangle, for scripted mouse input
      const cv::Rect r = cv::getWindowImageRect(kWin);
      std::ofstream(ready) << r.x << " " << r.y << " " << r.width << " " << r.height << "\n";
    }
    int saves = 0;
    for (;;) {
      const int key = cv::waitKey(30);
      // a stroke that ended during waitKey regenerates before any key (e.g. s) is handled
      if (s.lines_dirty) encode_lines(s);
      if (s.lines_dirty || s.edit_dirty) {
        regenerate(s);
        s.lines_dirty = s.edit_dirty = false;
        show(s);
      }
      if (key == 'q' || key == 27) break;
      if (key >= 0 && cv::getWindowProperty(kWin, cv::WND_PROP_VISIBLE) < 1) break;
      if (key == '[' || key == ']') {
        const int d = key == ']' ? 1 : -1;
        s.draw_size = std::clamp(s.draw_size + d, 2, 8);  // the original's slider ranges
        s.erase_size = std::clamp(s.erase_size + 2 * d, 6, 14);
        show(s);
      } else if (key == 'u' && !s.undo.empty()) {
        s.canvas = s.undo.back();
        s.undo.pop_back();
        s.lines_dirty = true;
      } else if (key == 'c') {
        s.undo.push_back(s.canvas.clone());
        s.canvas = s.initial_canvas.clone();
        s.lines_dirty = true;
      } else if (key == 's') {
        save(s, out, saves++);
      }
      if (s.lines_dirty) {  // undo / clear
        encode_lines(s);
        regenerate(s);
        s.lines_dirty = s.edit_dirty = false;
        show(s);
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "semm-editor: %s\n", e.what());
    return 1;
  }
}
