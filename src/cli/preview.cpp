// chainshift preview SOURCE TARGET -o OUT.png|.gif|.mp4 [--clip NAME] [--mapping F] [--settings F] [--size WxH]
//                   [--frames N] [rig options]
//
// A contact sheet of a retarget: N frames evenly spread over the clip, each as the source and the
// target side by side, in two views (three-quarter and side), the frame times labelled. The target
// is retargeted by the Vulkan backend on the renderer's own device, writing straight into the
// renderer's pose buffer (no copy through the host); a plan the kernel does not cover is
// retargeted on the CPU and uploaded, and a note says so. The source is drawn from its own frames.
// OUT.gif / OUT.mp4: an animation of source | target (three-quarter view) through ffmpeg.
#ifdef CHAINSHIFT_WITH_RENDER

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include "chainshift/gpu.h"
#include "chainshift/io.h"
#include "chainshift/render.h"
#include "commands.h"
#include "common.h"
#include "rig_options.h"
#include "sheet.h"

namespace chainshift::cli {

namespace {

constexpr double kAnimationFps = 30.0;  // an animation's rate when --frames is not given

struct PreviewArgs {
  std::string source, target, output, clip, mapping, settings, weights, size = "256x256";
  int frames = 0;  // 0: not given (6 for a contact sheet, the clip at kAnimationFps for an animation)
  RigArgs source_rig, target_rig;
};

// The first executable `name` in $PATH, or empty.
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::string list = path;
  for (size_t start = 0; start <= list.size();) {
    const size_t end = std::min(list.find(':', start), list.size());
    const std::filesystem::path candidate = std::filesystem::path(list.substr(start, end - start)) / name;
    if (end > start && ::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    start = end + 1;
  }
  return "";
}

// `text` as one word for /bin/sh.
std::string shell_quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

void run_preview(const PreviewArgs& a) {
  const PixelSize cell = parse_size(a.size, "256x256");
  const std::string ext = lower(std::filesystem::path(a.output).extension().string());
  if (ext != ".png" && ext != ".gif" && ext != ".mp4")
    throw UsageError("--output: '" + a.output + "' must end in .png (a contact sheet), .gif or .mp4 (an animation)");
  const bool animation = ext != ".png";
  if (!animation && a.frames > 64) throw UsageError("--frames: " + std::to_string(a.frames) + " is more than 64 for a contact sheet");
  std::string ffmpeg;
  if (animation) {
    ffmpeg = find_on_path("ffmpeg");
    if (ffmpeg.empty()) throw Error(a.output + ": an animation is written through ffmpeg, which is not installed (package ffmpeg)");
  }
  RunInputs inputs;
  inputs.add(a.source, "the source");
  inputs.add(a.target, "the target");
  inputs.add(a.mapping, "--mapping");
  inputs.add(a.settings, "--settings");
  a.source_rig.add_inputs(inputs, "-source");
  a.target_rig.add_inputs(inputs, "-target");
  inputs.check_output(a.output, "the output");

  const auto start = std::chrono::steady_clock::now();
  const RetargetSettings settings = a.settings.empty() ? RetargetSettings{} : io::read_settings(a.settings).take();
  const Character source = io::load_character(a.source).take();
  const Character target = io::load_character(a.target).take();
  std::shared_ptr<Character> source_reference, target_reference;
  Rig s = a.source_rig.build(source, source_reference);
  Rig t = a.target_rig.build(target, target_reference);
  const ChainMapping mapping =
      a.mapping.empty() ? match_chains(s, t, parse_weights(a.weights).take()) : io::read_mapping(a.mapping, s, t).take();
  if (source.clips.empty()) throw Error(a.source + ": has no clips to preview");
  const Clip& clip = a.clip.empty() ? source.clips[0] : source.clips[find_clip_or_fail(source, a.source, a.clip)];
  const ClipWork work = prepare_clip(s, t, mapping, settings, clip, a.source, a.target).take();
  for (const auto& n : work.plan.notes) std::cout << "note: " << n << "\n";

  // N frames evenly over the clip, first and last included (an animation without --frames: the
  // clip at up to kAnimationFps).
  const int total = work.frames.frames;
  if (total <= 0) throw Error(a.source + ": clip '" + clip.name + "' has no frames");
  const float duration = work.frames.times.back() - work.frames.times.front();
  int wanted = a.frames > 0 ? a.frames : 6;
  if (animation && a.frames <= 0) wanted = std::max(1, static_cast<int>(std::ceil(duration * kAnimationFps)) + 1);

  gpu::ContextOptions context_options;
  context_options.graphics = true;
  context_options.pipeline_cache_path = default_pipeline_cache_path();
  gpu::Context context = gpu::Context::create(context_options).take();
  // The target is retargeted over the whole clip on the renderer's device, writing straight into
  // its pose buffer; the sheet shows the picked frames of it.
  PairScene pair;
  pair.source = &source;
  pair.target = &target;
  pair.source_rig = &s;
  pair.target_rig = &t;
  pair.work = &work;
  pair.frames = spread_frames(total, wanted);
  pair.cell_width = cell.width;
  pair.cell_height = cell.height;
  pair.log = [](const std::string& m) { std::cout << "note: " << m << "\n"; };
  PairRenderer view(context, pair);
  const int n = view.frames();

  if (animation) {
    // Frames of source | target (three-quarter view) as PNGs in a temporary folder, then ffmpeg.
    const std::filesystem::path folder = std::filesystem::temp_directory_path() /
                                         ("chainshift_preview_" + std::to_string(static_cast<long long>(::getpid())));
    std::filesystem::remove_all(folder);
    std::filesystem::create_directories(folder);
    struct RemoveFolder {
      std::filesystem::path path;
      ~RemoveFolder() {
        std::error_code ec;
        std::filesystem::remove_all(path, ec);
      }
    } remove_later{folder};
    for (int k = 0; k < n; ++k) {
      render::Image frame(2 * cell.width, cell.height, {255, 255, 255, 255});
      for (int side = 0; side < 2; ++side) {
        render::blit(frame, view.cell(k, render::ViewAngle::kThreeQuarter, side == 1), side * cell.width, 0);
        view.label(frame, side * cell.width, 0, k, side == 1);
      }
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.png", k);
      render::write_png((folder / name).string(), frame).take();
    }
    const double fps = n > 1 && duration > 0.0f ? (n - 1) / static_cast<double>(duration) : kAnimationFps;
    char rate[32];
    std::snprintf(rate, sizeof(rate), "%.4f", fps);
    // GIF: a palette made from the frames themselves; MP4: H.264, even sides, yuv420p for players.
    const std::string filter = ext == ".gif" ? "split[a][b];[a]palettegen[p];[b][p]paletteuse"
                                             : "pad=ceil(iw/2)*2:ceil(ih/2)*2,format=yuv420p";
    const std::string command = shell_quote(ffmpeg) + " -y -loglevel error -framerate " + rate + " -i " +
                                shell_quote((folder / "%06d.png").string()) + " -vf " + shell_quote(filter) +
                                (ext == ".mp4" ? " -c:v libx264 -movflags +faststart" : "") + " " + shell_quote(a.output);
    const int rc = std::system(command.c_str());
    if (rc != 0) throw Error(a.output + ": ffmpeg failed (exit status " + std::to_string(rc) + ")", ErrorCode::kIo);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    std::printf("animation %dx%d, %d frames at %.2f fps written to %s in %.0f ms on %s\n", 2 * cell.width, cell.height, n, fps,
                a.output.c_str(), ms, context.device_name().c_str());
    return;
  }

  const render::ViewAngle views[2] = {render::ViewAngle::kThreeQuarter, render::ViewAngle::kSide};
  const std::string title = std::filesystem::path(a.source).filename().string() + " (" + clip.name + ") -> " +
                            std::filesystem::path(a.target).filename().string() + ", " + std::to_string(n) + " of " +
                            std::to_string(total) + " frames";
  const render::Image sheet = view.contact_sheet(views, title);
  render::write_png(a.output, sheet).take();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("contact sheet %dx%d (%d frames x 2 views, cells %dx%d) written to %s in %.0f ms on %s\n", sheet.width, sheet.height, n,
              cell.width, cell.height, a.output.c_str(), ms, context.device_name().c_str());
}

}  // namespace

void register_preview(CLI::App& app) {
  auto a = std::make_shared<PreviewArgs>();
  CLI::App* sub = app.add_subcommand("preview", "Render a contact sheet of a retarget (Vulkan, offscreen)");
  add_input_options(sub);
  sub->add_option("source", a->source, "Source clip file")->required();
  sub->add_option("target", a->target, "Target character file")->required();
  sub->add_option("-o,--output", a->output,
                  "OUT.png: a contact sheet; OUT.gif or OUT.mp4: an animation of both side by side (through ffmpeg)")
      ->required();
  sub->add_option("--clip", a->clip, "Source clip to preview (default: the first)");
  sub->add_option("--mapping", a->mapping, "Mapping JSON (from `chainshift match -o`): used as is");
  sub->add_option("--settings", a->settings, "Settings JSON: IK per chain, root motion, rest alignment, fps");
  sub->add_option("--weights", a->weights, "root=..,end=..,dir=..,median=..,length=..,name=..,min=..")->check(weights_value());
  sub->add_option("--size", a->size, "Size of one view of one character, WIDTHxHEIGHT (default 256x256)");
  sub->add_option("--frames", a->frames,
                  "Frames evenly over the clip (default: 6 on a contact sheet, at most 64; the clip at 30 fps in an animation)")
      ->check(number_at_least(1, true));
  a->source_rig.add_to(sub, "-source", "source");
  a->target_rig.add_to(sub, "-target", "target");
  sub->callback([a] { run_preview(*a); });
}

}  // namespace chainshift::cli

#endif  // CHAINSHIFT_WITH_RENDER
