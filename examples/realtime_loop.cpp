// Real-time retargeting, as a game or a live preview runs it: set up once (load, match, compile the
// plan), then per displayed frame sample the source clip at the current time, retarget that one
// frame and turn the target's pose into a skinning palette (joint world matrix x inverse bind
// matrix, what a vertex shader multiplies vertices by). Nothing in the loop allocates.
//
// Usage: example_realtime_loop SOURCE TARGET [--clip NAME] [--rate HZ] [--every N]
//   --rate HZ   the display rate the loop steps the clip at (default 60)
//   --every N   print every Nth frame's cost (default: once per second of clip)
// Prints each printed frame's cost (sampling, retarget_frame, FK + palette, in microseconds) and a
// summary; exit code 0 when every palette entry is finite and the rest pose gives identity palettes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "chainshift/retarget.h"

namespace {

using Clock = std::chrono::steady_clock;

double microseconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

// palette[j] = world[j] * offset[j]: the skinning matrix of joint j (docs/method.md §0, SM_j = G_j * OM_j).
void skinning_palette(const chainshift::Skeleton& skeleton, std::span<const chainshift::Transform> local,
                      const glm::mat4& ancestor_world, std::span<glm::mat4> world, std::span<glm::mat4> palette) {
  chainshift::local_to_world(skeleton, local, ancestor_world, world);
  for (size_t j = 0; j < palette.size(); ++j) palette[j] = world[j] * skeleton.offset[j];
}

bool finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

float distance_from_identity(const glm::mat4& m) {
  float worst = 0.0f;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) worst = std::max(worst, std::abs(m[c][r] - (c == r ? 1.0f : 0.0f)));
  return worst;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace chainshift;
  std::string source_path, target_path, clip_name;
  double rate = 60.0;
  int every = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--clip" || a == "--rate" || a == "--every") && i + 1 < argc) {
      const char* v = argv[++i];
      if (a == "--clip") clip_name = v;
      if (a == "--rate") rate = std::atof(v);
      if (a == "--every") every = std::atoi(v);
    } else if (source_path.empty()) {
      source_path = a;
    } else if (target_path.empty()) {
      target_path = a;
    } else {
      source_path.clear();
      break;
    }
  }
  if (source_path.empty() || target_path.empty() || !(rate > 0.0)) {
    std::fprintf(stderr, "usage: example_realtime_loop SOURCE TARGET [--clip NAME] [--rate HZ] [--every N]\n");
    return 2;
  }

  // ---- set-up, once: load, match, compile ----
  const auto t0 = Clock::now();
  auto source = io::load_character(source_path);
  auto target = io::load_character(target_path);
  if (!source || !target) {
    std::fprintf(stderr, "example_realtime_loop: %s\n", (!source ? source.error() : target.error()).what());
    return 1;
  }
  const Character& s = source.value();
  const Character& t = target.value();
  const int clip_index = s.find_clip(clip_name);
  if (clip_index < 0) {
    std::fprintf(stderr, "example_realtime_loop: %s has no clip '%s'\n", source_path.c_str(), clip_name.c_str());
    return 1;
  }
  const Clip& clip = s.clips[clip_index];
  Result<Rig> source_rig = make_rig(s), target_rig = make_rig(t);
  if (!source_rig || !target_rig) {
    std::fprintf(stderr, "example_realtime_loop: %s\n", (!source_rig ? source_rig.error() : target_rig.error()).what());
    return 1;
  }
  const ChainMapping mapping = match_chains(source_rig.value(), target_rig.value());
  RetargetSettings settings;  // IK on the legs, foot contact, align rest poses
  Result<RetargetPlan> compiled = compile_plan(source_rig.value(), target_rig.value(), mapping, settings, &clip);
  if (!compiled) {
    std::fprintf(stderr, "example_realtime_loop: %s\n", compiled.error().what());
    return 1;
  }
  // The plan holds the settings resolved; a UI that changes d, IK or root motion calls
  // apply_settings(plan, settings) between frames, without recompiling.
  RetargetPlan& plan = compiled.value();
  const auto t1 = Clock::now();

  // Buffers the loop reuses: the caller owns every output.
  FrameScratch scratch;
  scratch.reserve(plan);
  std::vector<Transform> source_local(static_cast<size_t>(s.skeleton.joint_count()));
  std::vector<Transform> target_local(static_cast<size_t>(plan.target_joints));
  std::vector<glm::mat4> target_world(target_local.size()), palette(target_local.size());
  glm::mat4 source_ancestor(1.0f);

  // The bind pose gives identity palettes (the mesh as authored): the convention check.
  skinning_palette(t.skeleton, t.skeleton.rest_local, t.skeleton.ancestor_world, target_world, palette);
  float rest_error = 0.0f;
  for (const glm::mat4& m : palette) rest_error = std::max(rest_error, distance_from_identity(m));

  const int frames = std::max(1, static_cast<int>(std::floor((clip.end_time() - clip.start_time()) * rate)) + 1);
  if (every <= 0) every = std::max(1, static_cast<int>(std::lround(rate)));
  std::printf("%s (clip '%s', %.2f s) -> %s: %d target joints, set-up %.1f ms; stepping at %.0f Hz, %d frames\n",
              source_path.c_str(), clip.name.c_str(), clip.end_time() - clip.start_time(), target_path.c_str(),
              plan.target_joints, std::chrono::duration<double, std::milli>(t1 - t0).count(), rate, frames);

  // ---- the loop: one displayed frame per iteration ----
  std::vector<double> cost(static_cast<size_t>(frames));
  bool all_finite = true;
  glm::vec3 pelvis_min(INFINITY), pelvis_max(-INFINITY);
  for (int f = 0; f < frames; ++f) {
    const float time = clip.start_time() + static_cast<float>(f / rate);
    const auto a = Clock::now();
    sample_clip(s.skeleton, clip, time, source_local, source_ancestor);
    const auto b = Clock::now();
    if (Status ok = retarget_frame(plan, source_local, source_ancestor, target_local, scratch); !ok) {
      std::fprintf(stderr, "example_realtime_loop: %s\n", ok.error().what());
      return 1;
    }
    const auto c = Clock::now();
    skinning_palette(t.skeleton, target_local, plan.target_ancestor[0], target_world, palette);
    const auto d = Clock::now();
    // A renderer would now copy `palette` into its joint-matrix buffer.
    for (const glm::mat4& m : palette) all_finite = all_finite && finite(m);
    const glm::vec3 pelvis(target_world[plan.target_pelvis][3]);
    pelvis_min = glm::min(pelvis_min, pelvis);
    pelvis_max = glm::max(pelvis_max, pelvis);
    cost[f] = microseconds(a, d);
    if (f % every == 0)
      std::printf("frame %5d  t=%7.3f s  sample %6.1f us  retarget_frame %6.1f us  palette %6.1f us  total %6.1f us\n",
                  f, time, microseconds(a, b), microseconds(b, c), microseconds(c, d), cost[f]);
  }

  std::vector<double> sorted = cost;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0.0;
  for (double v : cost) sum += v;
  const double mean = sum / frames;
  const double p99 = sorted[std::min<size_t>(sorted.size() - 1, static_cast<size_t>(0.99 * sorted.size()))];
  const float height = rest_height(t.skeleton);
  std::printf("per frame: mean %.1f us, median %.1f us, p99 %.1f us, max %.1f us (%.2f %% of a %.0f Hz frame)\n", mean,
              sorted[sorted.size() / 2], p99, sorted.back(), 100.0 * mean / (1e6 / rate), rate);
  std::printf("pelvis travelled %.2f x %.2f x %.2f target heights; rest-pose palette within %.1e of identity\n",
              (pelvis_max.x - pelvis_min.x) / height, (pelvis_max.y - pelvis_min.y) / height,
              (pelvis_max.z - pelvis_min.z) / height, rest_error);
  if (!all_finite || rest_error > 1e-4f) {
    std::fprintf(stderr, "example_realtime_loop: FAILED (finite palettes: %d, rest palette error %.2e)\n", all_finite,
                 rest_error);
    return 1;
  }
  return 0;
}
