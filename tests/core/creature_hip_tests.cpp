// The hip as a stop of the joint pairing on creature legs (issue 11). The Apatosaurus's legs start
// with a level hip-width bone (BackLeg, FrontLeg) from its body control; the Horse's hind leg starts
// with a short pelvis bone (BackShoulder) and its hip joint (BackLeg) right after. The Horse's IK paws
// stand 0.09 of height up, so these are legs in the wider sense only (no ankle or knee stops), and
// pairing by arc length alone gave the Horse's hip the Apatosaurus's level bone: its thighs pointed
// sideways (95 deg off, the evaluator's back_left_thigh). Branch point -> hip -> end pairs hip with hip.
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

// The Apatosaurus's Walk onto the Horse, with the default mapping.
class ApatosaurusOntoHorse : public ::testing::Test {
 protected:
  void SetUp() override {
    const int k = apatosaurus->character.find_clip("Armature|Apatosaurus_Walk");
    ASSERT_GE(k, 0);
    walk = &apatosaurus->character.clips[static_cast<size_t>(k)];
  }
  ClipWork work(const RetargetSettings& settings = {}) const {
    return prepare_clip(apatosaurus->rig, horse->rig, mapping, settings, *walk, "source", "target").take();
  }
  const std::unique_ptr<testing::Loaded> apatosaurus = testing::load("quaternius/Apatosaurus.glb");
  const std::unique_ptr<testing::Loaded> horse = testing::load("quaternius/Horse.glb");
  const ChainMapping mapping = match_chains(apatosaurus->rig, horse->rig);
  const Clip* walk = nullptr;
};

TEST_F(ApatosaurusOntoHorse, TheHorsesHipTakesTheApatosaurusHipJointNotItsLevelBone) {
  const Skeleton& ss = apatosaurus->character.skeleton;
  const Skeleton& ts = horse->character.skeleton;
  RetargetSettings imitation;  // the pairing alone: no IK moves the legs
  imitation.defaults.ik = IkMode::kOff;
  const ClipWork work = this->work(imitation);
  auto driver = [&](const char* target_joint) {
    const int j = ts.find(target_joint);
    EXPECT_GE(j, 0) << target_joint;
    if (j < 0) return std::string("?");
    const int d = work.plan.driver[static_cast<size_t>(j)];
    return d >= 0 ? ss.names[static_cast<size_t>(d)] : std::string("-");
  };
  for (const char* side : {"L", "R"}) {
    const std::string s(side);
    EXPECT_EQ(driver(("BackShoulder." + s).c_str()), "BackLeg." + s);  // the level bone: pelvis bone
    EXPECT_EQ(driver(("BackLeg." + s).c_str()), "BackUpLeg." + s);     // hip joint: hip joint
    EXPECT_EQ(driver(("FrontUpperLeg." + s).c_str()), "FrontUpLeg." + s);
  }
  const DenseClip out = retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
  const std::vector<SegmentLabel> source = {{"thigh.L", "BackUpLeg.L", "BackLowLeg.L"},
                                            {"thigh.R", "BackUpLeg.R", "BackLowLeg.R"},
                                            {"upper.L", "FrontUpLeg.L", "FrontLowLeg.L"},
                                            {"upper.R", "FrontUpLeg.R", "FrontLowLeg.R"}};
  const std::vector<SegmentLabel> target = {{"thigh.L", "BackLeg.L", "BackUpperLeg.L"},
                                            {"thigh.R", "BackLeg.R", "BackUpperLeg.R"},
                                            {"upper.L", "FrontUpperLeg.L", "FrontLowerLeg.L"},
                                            {"upper.R", "FrontUpperLeg.R", "FrontLowerLeg.R"}};
  const DirectionReport r = limb_direction_errors(apatosaurus->rig, world_transforms(ss, work.frames), source, horse->rig,
                                                  world_transforms(ts, out), target, out.frames)
                                .take();
  ASSERT_EQ(r.segments.size(), source.size());
  for (const auto& seg : r.segments) {
    std::printf("  %-8s %.3f / %.3f deg\n", seg.name.c_str(), seg.mean_deg, seg.p95_deg);
    // Imitated, each target bone follows its source bone exactly (rest-aligned).
    EXPECT_LE(seg.mean_deg, 0.5f) << seg.name;
    EXPECT_LE(seg.p95_deg, 1.0f) << seg.name;
  }
}

// The Apatosaurus's own Walk keeps its front IK feet still for the whole clip while its legs walk on
// and leave them (up to 0.2 of its height): a contact the source does not stand on is not planted.
// Its hind feet leave their legs too. Held anyway, the Horse's front legs bent 23-37 deg off the
// source's (the evaluator's front lower legs) and its shoulders 7.6 deg. Contacts of feet that stay on
// their legs (CMU's, the Stag's Walk) still plant.
TEST_F(ApatosaurusOntoHorse, AFootThatLeavesItsOwnLegIsNotPlanted) {
  const ClipWork work = this->work();
  const Skeleton& ss = apatosaurus->character.skeleton;
  bool front_contact = false;
  for (const FootContact& c : work.contacts)
    front_contact |= ss.names[static_cast<size_t>(c.joint)] == "FrontFoot.L" && c.last - c.first + 1 == work.frames.frames;
  ASSERT_TRUE(front_contact) << "detection finds the still front foot";
  const std::vector<glm::vec4> table = plant_targets(work.plan, work.frames, work.contacts);
  int front = 0;
  for (size_t c = 0; c < work.plan.ik_chains.size(); ++c) {
    const std::string& name = work.plan.ik_chains[c].name;
    if (name.rfind("FrontShoulder.", 0) != 0) continue;
    ++front;
    ASSERT_TRUE(work.plan.ik_chains[c].plant) << name;
    for (size_t f = 0; f < static_cast<size_t>(work.frames.frames); ++f) ASSERT_EQ(table[f * plant_row(work.plan) + c].w, 0.0f) << name << " frame " << f;
  }
  EXPECT_EQ(front, 2);

  // The Stag's IK hooves stay on its legs through its Walk: planted.
  const auto stag = testing::load("quaternius/Stag.glb");
  const auto fox = testing::load("Fox.glb");
  const Clip& stag_walk = stag->character.clips[static_cast<size_t>(stag->character.find_clip("AnimalArmature|Walk"))];
  const ClipWork held = prepare_clip(stag->rig, fox->rig, match_chains(stag->rig, fox->rig), {}, stag_walk, "source", "target").take();
  const std::vector<glm::vec4> held_table = plant_targets(held.plan, held.frames, held.contacts);
  int planted = 0;
  for (const glm::vec4& e : held_table) planted += e.w == 1.0f;
  EXPECT_GT(planted, 0);
}

// The dinosaurs' pelvis control (Body) floats 0.3-0.45 of their height above the hips: the pelvis's
// rest alignment measures the spine's pitch from the spine chain's first joint instead. The
// Apatosaurus's spine line (Hips -> Neck) onto the Horse's (Back -> Neck1) was 16.5 deg off on every
// frame.
TEST_F(ApatosaurusOntoHorse, AFloatingPelvisControlDoesNotTiltTheSpine) {
  const ClipWork work = this->work();
  const DenseClip out = retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
  const DirectionReport r =
      limb_direction_errors(apatosaurus->rig, world_transforms(apatosaurus->character.skeleton, work.frames), {{"spine", "Hips", "Neck"}},
                            horse->rig, world_transforms(horse->character.skeleton, out), {{"spine", "Back", "Neck1"}}, out.frames)
          .take();
  ASSERT_EQ(r.segments.size(), 1u);
  std::printf("  spine %.2f / %.2f deg\n", r.segments[0].mean_deg, r.segments[0].p95_deg);
  EXPECT_LE(r.segments[0].mean_deg, 14.5f);
}

}  // namespace
}  // namespace chainshift
