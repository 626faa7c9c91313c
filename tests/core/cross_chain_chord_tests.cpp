// Chords across chains (issue 11): a target bone that leads into a chain of one joint is the only
// bone the target has for the whole source chain it stands for, so it follows the source's chord to
// the joint that drives that one-joint chain. The Quaternius George mech ends its torso chain at
// Neck, where the shoulders branch off, and its head is a chain of its own: its one Neck -> Head
// bone spans CMU's Spine1, Neck and Neck1.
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

TEST(CrossChainChord, GeorgesNeckFollowsTheSourceNeckAndKeepsTheShoulders) {
  const auto cmu = testing::load("cmu_01_01.bvh");
  const auto george = testing::load("quaternius/George.glb");
  const Skeleton& ss = cmu->character.skeleton;
  const Skeleton& ts = george->character.skeleton;
  const ChainMapping m = match_chains(cmu->rig, george->rig);
  const Clip& clip = cmu->character.clips[0];
  const ClipWork work = prepare_clip(cmu->rig, george->rig, m, {}, clip, "source", "target").take();
  // The plan: George's Neck follows CMU's chord from Spine1 to Head (the driver of George's Head).
  const int neck = ts.find("Neck");
  ASSERT_GE(neck, 0);
  ASSERT_GE(work.plan.driver[static_cast<size_t>(neck)], 0);
  EXPECT_EQ(ss.names[static_cast<size_t>(work.plan.driver[static_cast<size_t>(neck)])], "Spine1");
  ASSERT_GE(work.plan.chord_to[static_cast<size_t>(neck)], 0);
  EXPECT_EQ(ss.names[static_cast<size_t>(work.plan.chord_to[static_cast<size_t>(neck)])], "Head");
  // A chain whose next chain has bones of its own takes no such chord: RobotExpressive's torso end
  // (its Neck-Head chain carries the bend; the chord would only turn the shoulders).
  const auto robot = testing::load("RobotExpressive.glb");
  const RetargetPlan robot_plan = compile_plan(cmu->rig, robot->rig, match_chains(cmu->rig, robot->rig), {}, &clip).take();
  const int torso = robot->character.skeleton.find("Torso");
  ASSERT_GE(torso, 0);
  EXPECT_EQ(robot_plan.chord_to[static_cast<size_t>(torso)], -1);

  const DenseClip out = retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
  const std::vector<SegmentLabel> source = {{"neck", "Neck1", "Head"}, {"shoulders", "RightArm", "LeftArm"}};
  const std::vector<SegmentLabel> target = {{"neck", "Neck", "Head"}, {"shoulders", "UpperArm.R", "UpperArm.L"}};
  const DirectionReport r = limb_direction_errors(cmu->rig, world_transforms(ss, work.frames), source, george->rig,
                                                  world_transforms(ts, out), target, out.frames)
                                .take();
  ASSERT_EQ(r.segments.size(), 2u);
  for (const auto& s : r.segments) std::printf("  %-10s %.2f / %.2f deg\n", s.name.c_str(), s.mean_deg, s.p95_deg);
  // Measured: neck 12.4 / 28.6 deg (mean / p95, the evaluator) when George's Neck imitated Spine1 alone.
  EXPECT_LE(r.segments[0].mean_deg, 6.0f);
  EXPECT_LE(r.segments[0].p95_deg, 14.0f);
  // The shoulders turn with the neck's joint, a little.
  EXPECT_LE(r.segments[1].mean_deg, 3.0f);
}

}  // namespace
}  // namespace chainshift
