// The smallest host of chainshift: load two bundled characters, match their chains, compile a plan
// and retarget one frame, then check it against retarget_clip and print what a test can check.
// Usage: consumer DATA_DIR (the checkout's tests/data). Exit code 0 when every check holds.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "chainshift/retarget.h"
#ifdef CONSUMER_WITH_GPU
#include "chainshift/gpu.h"
#endif
#ifdef CONSUMER_WITH_RENDER
#include "chainshift/render.h"
#endif

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer DATA_DIR\n");
    return 2;
  }
  using namespace chainshift;
  const std::string data = argv[1];
  auto source = io::load_character(data + "/cesiumman_walk.bvh");
  auto target = io::load_character(data + "/RobotExpressive.glb");
  if (!source || !target) {
    std::fprintf(stderr, "consumer: %s\n", (!source ? source.error() : target.error()).what());
    return 1;
  }
  // take(): the value, or the Error thrown (this program lets it end the run).
  const Rig source_rig = make_rig(source.value()).take();
  const Rig target_rig = make_rig(target.value()).take();
  const ChainMapping mapping = match_chains(source_rig, target_rig);
  int matched = 0;
  for (const ChainPair& p : mapping.pairs) matched += p.source_chain >= 0;

  const RetargetSettings settings;
  const Clip& clip = source.value().clips.front();
  const RetargetPlan plan = compile_plan(source_rig, target_rig, mapping, settings, &clip).take();
  const DenseClip frames = sample_dense(source.value().skeleton, clip);

  FrameScratch scratch;
  scratch.reserve(plan);
  std::vector<Transform> pose(static_cast<size_t>(plan.target_joints));
  const int f = frames.frames / 2;
  retarget_frame(plan, frames.frame(f), frames.ancestor_world[f], pose, scratch).take();

  // The same frame through retarget_clip: bit-identical, and every value finite.
  const DenseClip clip_out = retarget_clip(plan, frames, 1).take();
  bool same = true, finite = true;
  for (int j = 0; j < plan.target_joints; ++j) {
    const Transform& a = pose[j];
    const Transform& b = clip_out.frame(f)[j];
    same = same && a.translation == b.translation && a.rotation == b.rotation && a.scale == b.scale;
    for (int k = 0; k < 4; ++k) finite = finite && std::isfinite(a.rotation[k]);
    for (int k = 0; k < 3; ++k) finite = finite && std::isfinite(a.translation[k]) && std::isfinite(a.scale[k]);
  }
  std::printf("consumer: %d of %zu target chains matched, %d target joints, frame %d of %d retargeted\n", matched,
              mapping.pairs.size(), plan.target_joints, f, frames.frames);
#ifdef CONSUMER_WITH_GPU
  // Linking the Vulkan backend is what this checks; the device itself is the examples' business.
  auto context = gpu::Context::create();
  std::printf("consumer: gpu backend linked, device: %s\n",
              context ? context.value().device_name().c_str() : context.error().what());
#endif
#ifdef CONSUMER_WITH_RENDER
  // Likewise the preview renderer: its image drawing (stb's font) runs without a device.
  chainshift::render::Image image(64, 16, {255, 255, 255, 255});
  chainshift::render::draw_text(image, 2, 2, "chainshift", {0, 0, 0, 255});
  std::printf("consumer: render linked, text %d pixels wide\n", chainshift::render::text_width("chainshift"));
#endif
  if (!same || !finite || matched < 5) {
    std::fprintf(stderr, "consumer: FAILED (same as retarget_clip: %d, finite: %d, matched: %d)\n", same, finite,
                 matched);
    return 1;
  }
  std::printf("consumer: ok\n");
  return 0;
}
