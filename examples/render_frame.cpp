// A retargeted frame drawn on the device that retargeted it: one gpu::Context with graphics, the
// Vulkan retargeter writing the target's pose straight into the preview renderer's pose buffer
// (nothing goes through the host), the renderer's palette pass and draw in the same command
// buffer, the image read back and written as a PNG.
//
// Usage: example_render_frame SOURCE TARGET OUT.png [--time SECONDS] [--size PIXELS]
// Exit code 0: the image is written and shows the character; 1: a failure; 77: no Vulkan device
// with graphics (CTest counts 77 as skipped, except under CI=true).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "chainshift/device.h"
#include "chainshift/gpu.h"
#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "chainshift/render.h"
#include "chainshift/retarget.h"

namespace {

constexpr int kNoDevice = 77;

int fail(const std::string& message) {
  std::fprintf(stderr, "example_render_frame: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace chainshift;
  std::vector<std::string> files;
  float time = 1.0f;
  int size = 384;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--time" || a == "--size") && i + 1 < argc) {
      if (a == "--time") time = static_cast<float>(std::atof(argv[++i]));
      if (a == "--size") size = std::atoi(argv[++i]);
    } else {
      files.push_back(a);
    }
  }
  if (files.size() != 3 || size < 32 || size > 4096) {
    std::fprintf(stderr, "usage: example_render_frame SOURCE TARGET OUT.png [--time SECONDS] [--size PIXELS]\n");
    return 2;
  }

  // ---- the retarget, prepared on the host: load, match, plan, the source's dense frames ----
  auto source = io::load_character(files[0]);
  auto target = io::load_character(files[1]);
  if (!source || !target) return fail((!source ? source.error() : target.error()).what());
  const Character& s = source.value();
  const Character& t = target.value();
  if (s.clips.empty()) return fail(files[0] + " has no clip");
  Result<Rig> source_rig = make_rig(s), target_rig = make_rig(t);
  if (!source_rig || !target_rig) return fail((!source_rig ? source_rig.error() : target_rig.error()).what());
  const ChainMapping mapping = match_chains(source_rig.value(), target_rig.value());
  Result<ClipWork> prepared = prepare_clip(source_rig.value(), target_rig.value(), mapping, RetargetSettings{}, s.clips[0], files[0], files[1]);
  if (!prepared) return fail(prepared.error().what());
  const ClipWork& work = prepared.value();
  if (work.frames.frames <= 0) return fail("the clip has no frames");
  // The frame nearest `time`.
  int frame = 0;
  for (int f = 0; f < work.frames.frames; ++f)
    if (std::abs(work.frames.times[f] - time) < std::abs(work.frames.times[frame] - time)) frame = f;

  // ---- one device for both: a context whose queue has graphics as well as compute ----
  gpu::ContextOptions options;
  options.graphics = true;
  Result<gpu::Context> context = gpu::Context::create(options);
  if (!context) {
    std::fprintf(stderr, "example_render_frame: no Vulkan device with graphics: %s\n", context.error().what());
    return kNoDevice;
  }
  Result<gpu::VulkanRetargeter> retargeter = gpu::VulkanRetargeter::create(context.value());
  if (!retargeter) return fail(retargeter.error().what());
  render::RendererOptions render_options;
  render_options.width = render_options.height = size;
  Result<render::Renderer> renderer = render::Renderer::create(context.value(), render_options);
  if (!renderer) return fail(renderer.error().what());
  Result<io::CharacterMeshes> meshes = io::read_meshes(t);
  if (!meshes) return fail(meshes.error().what());
  Result<int> character = renderer.value().add_character(t.skeleton, meshes.value());
  if (!character) return fail(character.error().what());

  // The retargeter's output range is the renderer's pose buffer: slot 0 receives the frame.
  Result<int> plan = retargeter.value().add_plan(work.plan);
  if (!plan) return fail(plan.error().what());
  if (!retargeter.value().on_gpu(plan.value())) return fail("the plan runs on the CPU: " + retargeter.value().fallback_reason(plan.value()));
  if (Status st = renderer.value().reserve_poses(character.value(), 1); !st) return fail(st.error().what());
  const std::vector<gpu::Job> jobs = {{plan.value(), &work.frames, frame, 1, nullptr}};
  if (Status st = retargeter.value().stage(jobs, renderer.value().pose_output(character.value())); !st) return fail(st.error().what());

  // Where the character stands this frame, for the camera: a host knows it from its own scene;
  // here the CPU evaluates the same frame once (retarget_frame), which the image does not use.
  FrameScratch scratch;
  scratch.reserve(work.plan);
  std::vector<Transform> pose(static_cast<size_t>(work.plan.target_joints));
  if (Status st = retarget_frame(work.plan, work.frames.frame(frame), work.frames.ancestor_world[frame], pose, scratch); !st)
    return fail(st.error().what());
  std::vector<glm::mat4> world(pose.size());
  local_to_world(t.skeleton, pose, work.plan.target_ancestor[0], world);
  const Rig& rig = target_rig.value();
  const glm::vec3 floor = render::ground_below(world, rig.armature.pelvis, rig.frame.up);

  render::Scene scene;
  scene.camera = render::frame_camera(rig.frame, render::ViewAngle::kThreeQuarter, floor,
                                      std::max(rig.frame.height, render::mesh_extent(meshes.value(), rig.frame)), 1.0f);
  scene.grid_center = floor;
  scene.grid_up = rig.frame.up;
  scene.grid_spacing = 0.25f * rig.frame.height;
  render::CharacterDraw draw;
  draw.character = character.value();
  draw.pose = 0;
  scene.draws.push_back(draw);
  // The retarget's dispatches, then the palette pass that reads what they wrote, then the draw: one
  // command buffer, one submission.
  Result<render::Image> image =
      renderer.value().render(scene, [&](VkCommandBuffer cmd) { return retargeter.value().record(cmd); });
  if (!image) return fail(image.error().what());
  if (Result<std::vector<DenseClip>> done = retargeter.value().collect(); !done) return fail(done.error().what());
  if (Status st = render::write_png(files[2], image.value()); !st) return fail(st.error().what());

  // The character is in the picture: enough pixels differ from the background (the corner).
  const render::Image& im = image.value();
  const glm::u8vec4 background = im.at(0, 0);
  long long covered = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const glm::u8vec4 p = im.at(x, y);
      covered += std::abs(p.r - background.r) + std::abs(p.g - background.g) + std::abs(p.b - background.b) > 24;
    }
  const double fraction = static_cast<double>(covered) / (static_cast<double>(im.width) * im.height);
  std::printf("example_render_frame: %s frame %d (t=%.2f s) onto %s, retargeted and drawn on %s: %dx%d, %.1f %% covered -> %s\n",
              files[0].c_str(), frame, work.frames.times[frame], files[1].c_str(), context.value().device_name().c_str(), im.width,
              im.height, 100.0 * fraction, files[2].c_str());
  if (fraction < 0.02) return fail("the image shows almost nothing");
  return 0;
}
