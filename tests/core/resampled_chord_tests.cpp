// Chords resampled along the chain (issue 11): where a target chain's joints sit at other places
// along it than the source's, a target bone follows the source's polyline between the points at its
// own two ends' places, not the chord between the nearest source joints. The Stag's tail bends up
// over its long first bone and down over its short second one; the Fox's tail has a short first
// bone and a long second one. Joint to joint, the Fox's second bone took the Stag's short downward
// bone and the Fox's tail pointed 24 deg off the Stag's, base to tip, on every frame.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "../loaded_rig.h"
#include "../test_util.h"
#include "chainshift/device.h"
#include "chainshift/metrics.h"
#include "chainshift/retarget.h"

namespace chainshift {
namespace {

TEST(ResampledChord, TheFoxsTailFollowsTheStagsTailBaseToTip) {
  const auto stag = testing::load("quaternius/Stag.glb");
  const auto fox = testing::load("Fox.glb");
  const Skeleton& ss = stag->character.skeleton;
  const Skeleton& ts = fox->character.skeleton;
  const int k = stag->character.find_clip("AnimalArmature|Walk");
  ASSERT_GE(k, 0);
  const Clip& clip = stag->character.clips[static_cast<size_t>(k)];
  const ClipWork work =
      prepare_clip(stag->rig, fox->rig, match_chains(stag->rig, fox->rig), {}, clip, "source", "target").take();
  // The plan: the Fox's second tail bone starts between the Stag's Tail2 and Tail1 and ends at Tail3.
  const int second = ts.find("b_Tail02_013");
  ASSERT_GE(second, 0);
  const size_t j = static_cast<size_t>(second);
  ASSERT_GE(work.plan.chord_to[j], 0);
  EXPECT_EQ(ss.names[static_cast<size_t>(work.plan.driver[j])], "Tail2");
  EXPECT_EQ(ss.names[static_cast<size_t>(work.plan.chord_to[j])], "Tail3");
  ASSERT_GE(work.plan.chord_from_next[j], 0);
  EXPECT_EQ(ss.names[static_cast<size_t>(work.plan.chord_from_next[j])], "Tail1");
  EXPECT_GT(work.plan.chord_from_t[j], 0.2f);
  EXPECT_LT(work.plan.chord_from_t[j], 0.8f);
  EXPECT_EQ(work.plan.chord_to_next[j], -1);

  const DenseClip out = retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
  const std::vector<SegmentLabel> source = {{"tail", "Tail1", "Tail3"}};
  const std::vector<SegmentLabel> target = {{"tail", "b_Tail01_012", "b_Tail03_014"}};
  const DirectionReport r = limb_direction_errors(stag->rig, world_transforms(ss, work.frames), source, fox->rig,
                                                  world_transforms(ts, out), target, out.frames)
                                .take();
  ASSERT_EQ(r.segments.size(), 1u);
  std::printf("  tail base to tip: %.2f / %.2f deg (mean / p95)\n", r.segments[0].mean_deg, r.segments[0].p95_deg);
  // Measured with the evaluator: 24.4 / 24.4 joint to joint, 11.5 / 11.5 resampled.
  EXPECT_LE(r.segments[0].p95_deg, 15.0f);
}

// Resampled ends change nothing where the two chains' joints already sit at the same places: a
// human neck (CMU's Neck1 -> Head onto CesiumMan's neck -> head) still follows the source's.
TEST(ResampledChord, AHumanNeckStillFollowsTheSourcesNeck) {
  const auto cmu = testing::load("cmu_01_01.bvh");
  const auto cesium = testing::load("cesiumman/CesiumMan.gltf");
  const Clip& clip = cmu->character.clips[0];
  const ClipWork work =
      prepare_clip(cmu->rig, cesium->rig, match_chains(cmu->rig, cesium->rig), {}, clip, "source", "target").take();
  const DenseClip out = retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
  const std::vector<SegmentLabel> source = {{"neck", "Neck1", "Head"}};
  const std::vector<SegmentLabel> target = {{"neck", "Skeleton_neck_joint_1", "Skeleton_neck_joint_2"}};
  const DirectionReport r = limb_direction_errors(cmu->rig, world_transforms(cmu->character.skeleton, work.frames), source,
                                                  cesium->rig, world_transforms(cesium->character.skeleton, out), target,
                                                  out.frames)
                                .take();
  ASSERT_EQ(r.segments.size(), 1u);
  std::printf("  neck: %.2f / %.2f deg (mean / p95)\n", r.segments[0].mean_deg, r.segments[0].p95_deg);
  EXPECT_LE(r.segments[0].p95_deg, 1.0f);  // the evaluator: 0.0 / 0.0 with and without resampling
}

}  // namespace
}  // namespace chainshift
