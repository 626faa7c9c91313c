// Output digests of the CPU retargeter over 840 cases, to prove a refactor changes no output bit.
//
//   output_digest [DATA_DIR] > digests.txt      (before and after the change, then diff the files)
//
// Cases: 7 (source clip, target) pairs of the bundled data times 120 settings (anchor 4 x d 2 x
// IK/solver 5 x root motion 3). Each case digests (FNV-1a 64 over the bytes of every output
// transform) the first 48 frames through retarget_clip on one thread (4-lane path) and the first 6
// frames through retarget_frame (one frame at a time), and prints one line:
//   <pair> <settings> <digest of retarget_clip> <digest of retarget_frame>
// The last line digests all lines. Bit identity holds for one compiler and flags (the Release build
// of scripts/build.sh); a different compiler may round differently and is not a regression.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "chainshift/io.h"
#include "chainshift/retarget.h"

#ifndef CHAINSHIFT_BENCH_DATA_DIR
#define CHAINSHIFT_BENCH_DATA_DIR "tests/data"
#endif

using namespace chainshift;

namespace {

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* data, size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  void add(const Transform& t) {
    add(&t.translation, sizeof t.translation);
    add(&t.rotation, sizeof t.rotation);
    add(&t.scale, sizeof t.scale);
  }
};

struct Loaded {
  Character character;
  Rig rig;
};

std::unique_ptr<Loaded> load(const std::string& dir, const std::string& file) {
  auto l = std::make_unique<Loaded>();
  l->character = io::load_character(dir + "/" + file).take();
  l->rig = make_rig(l->character).take();
  return l;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : CHAINSHIFT_BENCH_DATA_DIR;
  struct Pair {
    const char *source, *clip, *target;
  };
  const Pair pairs[] = {
      {"cmu_01_01.bvh", "", "rigify_human.glb"},
      {"cmu_01_01.bvh", "", "cesiumman/CesiumMan.gltf"},
      {"cmu_01_01.bvh", "", "RobotExpressive.glb"},
      {"cesiumman_walk.bvh", "", "cesiumman/CesiumMan.gltf"},
      {"KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", "kaykit_mannequin/manny_med_mod.gltf"},
      {"fox_run.bvh", "", "Fox.glb"},
      {"Fox.glb", "Run", "quaternius/Wolf.glb"},
  };
  const Anchor anchors[] = {Anchor::kAuto, Anchor::kRelative, Anchor::kWorld, Anchor::kFloor};
  const float ds[] = {1.0f, 0.5f};
  struct Ik {
    IkMode mode;
    Solver solver;
    const char* name;
  };
  const Ik iks[] = {{IkMode::kAuto, Solver::kFabrik, "auto"},
                    {IkMode::kOn, Solver::kFabrik, "fabrik"},
                    {IkMode::kOn, Solver::kCcd, "ccd"},
                    {IkMode::kOn, Solver::kJacobian, "jacobian"},
                    {IkMode::kOff, Solver::kFabrik, "off"}};
  Fnv all;
  int cases = 0;
  for (const Pair& p : pairs) {
    const auto source = load(dir, p.source);
    const auto target = load(dir, p.target);
    const int clip = *p.clip ? source->character.find_clip(p.clip) : 0;
    if (clip < 0) {
      std::fprintf(stderr, "%s: no clip %s\n", p.source, p.clip);
      return 1;
    }
    const ChainMapping mapping = match_chains(source->rig, target->rig);
    DenseClip dense = sample_dense(source->character.skeleton, source->character.clips[clip]);
    const int frames = std::min(dense.frames, 48);
    dense.frames = frames;
    dense.local.resize(static_cast<size_t>(frames) * dense.joints);
    dense.times.resize(frames);
    dense.ancestor_world.resize(frames);
    for (int root = 0; root < 3; ++root)
      for (const Ik& ik : iks)
        for (float d : ds)
          for (Anchor anchor : anchors) {
            RetargetSettings s;
            s.defaults.ik = ik.mode;
            s.defaults.solver = ik.solver;
            s.defaults.d = d;
            s.defaults.anchor = anchor;
            if (root == 1) s.root.in_place = true, s.root.horizontal_scale = 0.7f, s.root.vertical_scale = 1.2f;
            if (root == 2) s.root.foot_contact = false;
            const RetargetPlan plan = compile_plan(source->rig, target->rig, mapping, s, &source->character.clips[clip]).take();
            const DenseClip out = retarget_clip(plan, dense, 1).take();
            Fnv clip_digest, frame_digest;
            for (const Transform& t : out.local) clip_digest.add(t);
            FrameScratch scratch;
            scratch.reserve(plan);
            std::vector<Transform> pose(plan.target_joints);
            for (int f = 0; f < std::min(frames, 6); ++f) {
              retarget_frame(plan, dense.frame(f), dense.ancestor_world[f], pose, scratch).take();
              for (const Transform& t : pose) frame_digest.add(t);
            }
            char line[256];
            std::snprintf(line, sizeof line, "%s:%s->%s root%d-%s-d%.1f-anchor%d %016llx %016llx\n", p.source, p.clip, p.target,
                          root, ik.name, d, static_cast<int>(anchor), static_cast<unsigned long long>(clip_digest.h),
                          static_cast<unsigned long long>(frame_digest.h));
            std::fputs(line, stdout);
            all.add(line, std::strlen(line));
            ++cases;
          }
  }
  std::printf("all %d cases %016llx\n", cases, static_cast<unsigned long long>(all.h));
  return 0;
}
