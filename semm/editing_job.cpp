#include "semm/editing_job.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "host/autograd.h"
#include "preprocess/map_io.h"
#include "semm/editing_output.h"
#include "semm/expressions.h"

namespace fs = std::filesystem;

namespace semm::edit {

const char* command_name(Command c) {
  switch (c) {
    case Command::Reconstruct: return "reconstruct";
    case Command::EditExpression: return "edit-expression";
    case Command::Interpolate: return "interpolate";
    case Command::Animate: return "animate";
    case Command::EditAge: return "edit-age";
    case Command::AgeProgression: return "age-progression";
    case Command::EditLines: return "edit-lines";
  }
  return "?";
}

namespace {

bool is_sequence(const Job& j) {
  return (j.command == Command::EditExpression && j.all_expressions) || j.command == Command::Interpolate ||
         j.command == Command::Animate || j.command == Command::AgeProgression;
}

void require_existing(const std::string& path, const char* what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": " + what + " not found");
}

// "<dir>/<stem><suffix>" next to a single output file.
std::string sibling(const std::string& out, const std::string& suffix) {
  const fs::path p(out);
  return (p.parent_path() / (p.stem().string() + suffix)).string();
}

cv::Mat read_stroke_mask(const std::string& path) {
  if (path.empty()) return {};
  require_existing(path, "stroke mask");
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty()) throw std::runtime_error(path + ": cannot decode stroke mask");
  if (m.depth() != CV_8U) throw std::runtime_error(path + ": stroke mask must be an 8-bit image");
  return m;
}

void write_png8(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw std::runtime_error(path + ": cannot write image");
}

}  // namespace

void validate(const Job& j) {
  const std::string cmd = command_name(j.command);
  if (j.input.empty()) throw std::invalid_argument("expected an input map");
  require_existing(j.input, "input map");
  const std::string ie = prep::file_extension(j.input);
  if (ie != ".png" && ie != ".exr") throw std::runtime_error(j.input + ": input map must be a 16-bit .png or an .exr");
  if (j.output.empty()) throw std::invalid_argument("expected an output (-o)");
  if (j.model.checkpoint.empty()) throw std::invalid_argument("expected a checkpoint (--checkpoint FILE.safetensors)");
  require_existing(j.model.checkpoint, "checkpoint");
  if (!j.model.noise.empty()) require_existing(j.model.noise, "noise file");
  if (!j.in.lines.empty()) require_existing(j.in.lines, "line map");
  if (j.in.mask != "auto" && j.in.mask != "none") require_existing(j.in.mask, "face mask");
  validate(j.edit);
  if (is_sequence(j)) {
    std::error_code ec;
    if (fs::exists(j.output, ec) && !fs::is_directory(j.output, ec))
      throw std::runtime_error(j.output + ": " + cmd + " writes a sequence; -o must be a folder");
    if (j.formats.empty()) throw std::invalid_argument("no output format");
    for (const auto& f : j.formats)
      if (f != ".png" && f != ".exr") throw std::invalid_argument("unknown output format '" + f + "' (expected png or exr)");
    if (!j.video.empty() && j.video != "none") {
      const std::string ve = prep::file_extension(j.video);
      if (ve != ".gif" && ve != ".avi" && ve != ".mp4")
        throw std::runtime_error(j.video + ": unknown animation extension '" + ve + "' (expected .gif, .avi or .mp4)");
    }
  } else {
    const std::string oe = prep::file_extension(j.output);
    if (oe != ".png" && oe != ".exr") throw std::runtime_error(j.output + ": output must be a .png or .exr file");
  }
  switch (j.command) {
    case Command::EditExpression:
      if (!j.all_expressions && !j.edit.has_expression())
        throw std::invalid_argument("edit-expression needs --to NAME, --weights FILE or --all");
      if (j.all_expressions && j.edit.has_expression()) throw std::invalid_argument("--all cannot be combined with --to / --weights");
      break;
    case Command::Interpolate:
      if (!j.edit.has_expression()) throw std::invalid_argument("interpolate needs a target: --to NAME or --weights FILE");
      [[fallthrough]];
    case Command::AgeProgression:
      if (j.frames < 2 || j.frames > 100000) throw std::invalid_argument("--frames must be 2..100000");
      if (j.command == Command::AgeProgression && j.edit.has_age())
        throw std::invalid_argument("age-progression sweeps the age itself; --age is not allowed");
      break;
    case Command::Animate:
      if (j.clip.empty()) throw std::invalid_argument("animate needs --clip FILE");
      require_existing(j.clip, "blendshape clip");
      if (j.edit.has_expression()) throw std::invalid_argument("animate takes its expressions from the clip; --to / --weights are not allowed");
      break;
    case Command::EditAge:
      if (!j.edit.has_age()) throw std::invalid_argument("edit-age needs --age YEARS (16..68)");
      break;
    case Command::EditLines:
      if (j.draw.empty() && j.erase.empty()) throw std::invalid_argument("edit-lines needs --draw and/or --erase");
      if (!j.draw.empty()) require_existing(j.draw, "stroke mask");
      if (!j.erase.empty()) require_existing(j.erase, "stroke mask");
      break;
    case Command::Reconstruct: break;
  }
}

std::vector<std::string> run_job(const Job& j, const Model* preloaded) {
  validate(j);
  NoGrad ng;
  std::optional<Model> loaded;
  if (!preloaded) loaded.emplace(load_model(j.model));
  const Model& m = preloaded ? *preloaded : *loaded;

  // ---- input and latent ----
  PreparedInput in = prepare_input(j.input, j.in);
  PreparedInput enc = in;
  if (j.command == Command::EditLines) {
    cv::Mat lines = edit_line_map(in.lines, read_stroke_mask(j.draw), read_stroke_mask(j.erase), j.draw, j.erase);
    enc = with_lines(in, lines);
  }
  const Latent z = encode(m, {enc});

  // ---- result latents (expression first, then age) and their names ----
  LatentEdit age_only;
  age_only.age_years = j.edit.age_years;
  std::vector<std::string> names;
  Latent res;
  const bool seq = is_sequence(j);
  auto frame_names = [&](int n) {
    int width = 3;
    for (int k = n - 1; k >= 1000; k /= 10) ++width;
    for (int i = 0; i < n; ++i) {
      const std::string num = std::to_string(i);
      names.push_back("frame_" + std::string(size_t(std::max(0, width - int(num.size()))), '0') + num);
    }
  };
  switch (j.command) {
    case Command::Reconstruct:
    case Command::EditAge:
    case Command::EditLines: res = apply_edit(m, z, j.edit); break;
    case Command::EditExpression:
      if (j.all_expressions) {
        res = apply_edit(m, key_expressions(m, z), age_only);
        for (const auto& n : expression_names()) names.push_back(n);
      } else {
        res = apply_edit(m, z, j.edit);
      }
      break;
    case Command::Interpolate:
      res = apply_edit(m, interpolate_expression(m, z, expression_condition(j.edit), j.frames), age_only);
      frame_names(j.frames);
      break;
    case Command::Animate: {
      BlendshapeClip clip = read_clip(j.clip, j.fs_pro, j.max_frames);
      res = apply_edit(m, animate(m, z, clip), age_only);
      frame_names(int(clip.frames.size()));
      break;
    }
    case Command::AgeProgression: {
      LatentEdit e = j.edit;
      e.age_years = -1.f;
      res = age_progression(m, apply_edit(m, z, e), j.frames);
      frame_names(j.frames);
      break;
    }
  }
  const std::vector<DecodedMap> out = decode(m, res, j.decode_chunk);
  DecodedMap recon;
  if (j.sheet) recon = (!seq && j.edit.empty() && j.command != Command::EditLines) ? out[0] : decode(m, encode(m, {in}), 1)[0];

  // ---- files ----
  OutputSet files;
  const render::RenderOptions& ro = j.render_options;
  auto shaded = [&](const cv::Mat& x) { return render::render_shaded(x, ro); };
  if (!seq) {
    write_map(files.stage(j.output), out[0].disp, out[0].df, j.encoding);
    if (j.command == Command::Reconstruct)
      prep::write_line_map(files.stage(sibling(j.output, "_lines.png")), prep::extract_lines(out[0].disp, j.in.extract));
    if (j.command == Command::EditLines) prep::write_line_map(files.stage(sibling(j.output, "_lines.png")), enc.lines);
    if (j.render) write_png8(files.stage(sibling(j.output, "_render.png")), shaded(out[0].disp));
    if (j.sheet) {
      std::vector<cv::Mat> tiles = {shaded(in.disp), shaded(recon.disp), shaded(out[0].disp)};
      std::vector<std::string> labels = {"input", "reconstruction", command_name(j.command)};
      if (j.command == Command::EditLines) {
        tiles.insert(tiles.begin() + 1, render::overlay_lines(shaded(in.disp), enc.lines));
        labels.insert(labels.begin() + 1, "edited lines");
      }
      write_png8(files.stage(sibling(j.output, "_sheet.png")), render::make_sheet(tiles, labels, int(tiles.size())));
    }
  } else {
    files.make_dir(j.output);
    const fs::path dir(j.output);
    std::vector<cv::Mat> renders;
    const bool want_video = j.video != "none";
    for (size_t i = 0; i < out.size(); ++i) {
      for (const auto& f : j.formats) write_map(files.stage((dir / (names[i] + f)).string()), out[i].disp, out[i].df, j.encoding);
      if (j.render || want_video || j.sheet) renders.push_back(shaded(out[i].disp));
      if (j.render) write_png8(files.stage((dir / (names[i] + "_render.png")).string()), renders.back());
    }
    if (want_video) {
      const double fps = j.fps > 0 ? j.fps : (j.command == Command::Animate ? 30.0 : 15.0);
      const std::string video = j.video.empty() ? (dir / "sequence.gif").string() : j.video;
      write_animation(files.stage(video), renders, fps);
    }
    if (j.sheet) {
      std::vector<cv::Mat> tiles = {shaded(in.disp), shaded(recon.disp)};
      std::vector<std::string> labels = {"input", "reconstruction"};
      const size_t n = out.size(), k = std::min<size_t>(12, n);
      for (size_t t = 0; t < k; ++t) {
        const size_t i = k == 1 ? 0 : t * (n - 1) / (k - 1);
        tiles.push_back(renders[i]);
        labels.push_back(names[i]);
      }
      write_png8(files.stage((dir / "sheet.png").string()), render::make_sheet(tiles, labels, 7));
    }
  }
  files.commit();
  return files.files();
}

}  // namespace semm::edit
