// A horizontal biped onto an upright one (issue 11): the Quaternius Trex's run onto rigify_human, with
// no mapping and no hint. The Trex's arms hang from its body control, its spine is one chain from the
// hips to the head and its legs start with a level hip-width bone; rigify splits the spine at the
// shoulders and starts its legs at the hip. Three rules make the pair (README, "Any skeleton"): a
// limb is taken at its root-side chain, unmatched chains between matched ones are bridged, and a
// leg's hip is a stop of the joint pairing.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../loaded_rig.h"
#include "../test_util.h"
#include "chainshift/device.h"
#include "chainshift/metrics.h"
#include "chainshift/retarget.h"

namespace chainshift {
namespace {

std::string source_of(const testing::Loaded& s, const testing::Loaded& t, const ChainMapping& m, const char* target_chain) {
  const int c = t.rig.armature.find_chain(target_chain);
  EXPECT_GE(c, 0) << target_chain;
  if (c < 0) return "?";
  const int sc = m.pairs[static_cast<size_t>(c)].source_chain;
  return sc >= 0 ? s.rig.armature.chains[static_cast<size_t>(sc)].name : "-";
}

TEST(HorizontalBiped, TrexArmsTakeTheHumanArmsNotItsThumbs) {
  const auto trex = testing::load("quaternius/Trex.glb");
  const auto human = testing::load("rigify_human.glb");
  const ChainMapping m = match_chains(trex->rig, human->rig);
  EXPECT_EQ(source_of(*trex, *human, m, "shoulder.L"), "FrontLeg.L");
  EXPECT_EQ(source_of(*trex, *human, m, "shoulder.R"), "FrontLeg.R");
  EXPECT_EQ(source_of(*trex, *human, m, "thumb.01.L"), "-");
  EXPECT_EQ(source_of(*trex, *human, m, "thumb.01.R"), "-");
  EXPECT_EQ(source_of(*trex, *human, m, "thigh.L"), "BackLeg.L");
  EXPECT_EQ(source_of(*trex, *human, m, "thigh.R"), "BackLeg.R");
  EXPECT_EQ(source_of(*trex, *human, m, "spine.004"), "Hips");
  EXPECT_EQ(source_of(*trex, *human, m, "spine.001"), "-");
  // The unmatched torso chain pairs with the neck chain as one: the Trex's Hips..Head.
  const std::vector<int> bridge = bridged_chains(trex->rig, human->rig, m, human->rig.armature.find_chain("spine.004"));
  ASSERT_EQ(bridge.size(), 1u);
  EXPECT_EQ(human->rig.armature.chains[static_cast<size_t>(bridge[0])].name, "spine.001");
  // Nothing else is bridged (the arms and legs hang from matched chains).
  for (size_t c = 0; c < human->rig.armature.chains.size(); ++c)
    if (human->rig.armature.chains[c].name != "spine.004") {
      EXPECT_TRUE(bridged_chains(trex->rig, human->rig, m, static_cast<int>(c)).empty()) << human->rig.armature.chains[c].name;
    }
}

TEST(HorizontalBiped, TheThighTakesTheHipJointNotTheLevelHipBone) {
  const auto trex = testing::load("quaternius/Trex.glb");
  const auto human = testing::load("rigify_human.glb");
  for (const char* side : {"L", "R"}) {
    const std::string thigh = std::string("thigh.") + side;
    const JointPairing p = pair_joints(trex->rig, trex->rig.armature.find_chain(std::string("BackLeg.") + side), human->rig,
                                       human->rig.armature.find_chain(thigh));
    const Skeleton &ts = human->character.skeleton, &ss = trex->character.skeleton;
    for (size_t i = 0; i < p.target_nodes.size(); ++i) {
      const std::string t = ts.names[p.target_nodes[i].back()];
      const std::string s = ss.names[p.source_nodes[p.source_node[i]].back()];
      if (t == thigh) {
        EXPECT_EQ(s, std::string("BackUpLeg.") + side);
      } else if (t == std::string("shin.") + side) {
        EXPECT_EQ(s, std::string("BackLowLeg.") + side);
      }
    }
  }
}

// The default retarget of the run: arm, thigh and neck segments point as the Trex's do (canonical
// frames), frame by frame. Measured: at most 0.009 deg mean and 0.028 p95 (before these rules the
// arms were 95-115 deg off, matched to the thumbs, and the thighs 24, paired with the hip bone).
TEST(HorizontalBiped, TrexRunOntoTheHumanKeepsTheLimbDirections) {
  const auto trex = testing::load("quaternius/Trex.glb");
  const auto human = testing::load("rigify_human.glb");
  const Clip* run = nullptr;
  for (const Clip& c : trex->character.clips)
    if (c.name == "Armature|TRex_Run") run = &c;
  ASSERT_NE(run, nullptr);
  const ChainMapping m = match_chains(trex->rig, human->rig);
  const ClipWork work = prepare_clip(trex->rig, human->rig, m, {}, *run, "source", "target").take();
  const DenseClip out = retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
  const std::vector<SegmentLabel> source = {
      {"upper_arm.L", "FrontUpLeg.L", "FrontLowLeg.L"}, {"forearm.L", "FrontLowLeg.L", "FrontFoot.L"},
      {"upper_arm.R", "FrontUpLeg.R", "FrontLowLeg.R"}, {"forearm.R", "FrontLowLeg.R", "FrontFoot.R"},
      {"thigh.L", "BackUpLeg.L", "BackLowLeg.L"},       {"thigh.R", "BackUpLeg.R", "BackLowLeg.R"},
      {"neck", "Neck", "Head"}};
  const std::vector<SegmentLabel> target = {
      {"upper_arm.L", "upper_arm.L", "forearm.L"}, {"forearm.L", "forearm.L", "hand.L"},
      {"upper_arm.R", "upper_arm.R", "forearm.R"}, {"forearm.R", "forearm.R", "hand.R"},
      {"thigh.L", "thigh.L", "shin.L"},            {"thigh.R", "thigh.R", "shin.R"},
      {"neck", "spine.004", "spine.006"}};
  const DenseClip frames = sample_dense(trex->character.skeleton, *run);
  const DirectionReport r =
      limb_direction_errors(trex->rig, world_transforms(trex->character.skeleton, frames), source, human->rig,
                            world_transforms(human->character.skeleton, out), target, out.frames)
          .take();
  ASSERT_EQ(r.segments.size(), source.size());
  for (const auto& s : r.segments) {
    std::printf("  %-12s %.3f / %.3f deg\n", s.name.c_str(), s.mean_deg, s.p95_deg);
    // The neck: rigify's spine.004-006 resample the Trex's spine and neck along their length
    // (resampled chords: the evaluator's spine 5.1 -> 1.4 deg, its neck 0.0 -> 1.3).
    const bool neck = s.name == "neck";
    EXPECT_LE(s.mean_deg, neck ? 2.0f : 0.1f) << s.name;
    EXPECT_LE(s.p95_deg, neck ? 2.0f : 0.2f) << s.name;
  }
}

}  // namespace
}  // namespace chainshift
