// The compiled plan as both backends execute it: settings resolved by apply_settings, tables checked
// by validate(), and the entry points refusing what does not fit (Results, never a crash).
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "../loaded_rig.h"
#include "../retarget_util.h"
#include "chainshift/retarget.h"

namespace chainshift {
namespace {

struct Compiled {
  std::unique_ptr<testing::Loaded> source, target;
  RetargetPlan plan;
};

Compiled compile(const char* source, const char* target, const RetargetSettings& st = {}) {
  Compiled c{testing::load(source), testing::load(target), {}};
  const ChainMapping m = match_chains(c.source->rig, c.target->rig);
  c.plan = compile_plan(c.source->rig, c.target->rig, m, st, &c.source->character.clips[0]).take();
  return c;
}

TEST(Plan, ApplySettingsResolvesEveryRule) {
  Compiled c = compile("cmu_01_01.bvh", "rigify_human.glb");
  RetargetPlan& p = c.plan;
  // Defaults: IK auto solves the legs only, the anchor resolves to contact, foot contact is on.
  int legs = 0;
  for (const auto& chain : p.ik_chains) {
    EXPECT_EQ(chain.solve, chain.leg) << chain.name;
    EXPECT_EQ(chain.anchor, Anchor::kContact) << chain.name;
    legs += chain.leg;
  }
  EXPECT_EQ(legs, 2);
  EXPECT_TRUE(p.root_rules.foot_contact);
  // Per chain and root settings, applied without recompiling.
  RetargetSettings st;
  st.defaults.ik = IkMode::kOff;
  ChainSettings arm;
  arm.ik = IkMode::kOn;
  arm.solver = Solver::kJacobian;
  arm.anchor = Anchor::kWorld;
  arm.d = 0.25f;
  arm.iterations = 7;
  const std::string arm_name = p.ik_chains.back().name;
  st.chains[arm_name] = arm;
  st.root.foot_contact = false;
  st.root.in_place = true;
  st.root.vertical_scale = 0.5f;
  apply_settings(p, st);
  for (const auto& chain : p.ik_chains) {
    EXPECT_EQ(chain.solve, chain.name == arm_name) << chain.name;
    if (chain.name != arm_name) continue;
    EXPECT_EQ(chain.solver, Solver::kJacobian);
    EXPECT_EQ(chain.anchor, Anchor::kWorld);
    EXPECT_EQ(chain.d, 0.25f);
    EXPECT_EQ(chain.iterations, 7);
  }
  EXPECT_FALSE(p.root_rules.foot_contact);
  EXPECT_TRUE(p.root_rules.in_place);
  EXPECT_EQ(p.root_rules.vertical_scale, 0.5f);
  EXPECT_TRUE(validate(p).ok());
}

TEST(Plan, SameRigNeverSolvesAutoIkNorMovesThePelvisForContact) {
  Compiled c = compile("cesiumman_walk.bvh", "cesiumman/CesiumMan.gltf");
  ASSERT_TRUE(c.plan.same_rig);
  for (const auto& chain : c.plan.ik_chains) EXPECT_FALSE(chain.solve) << chain.name;
  EXPECT_FALSE(c.plan.root_rules.foot_contact);
}

TEST(Plan, CompiledPlansOfEveryShapeValidate) {
  for (const char* target : {"rigify_human.glb", "RobotExpressive.glb", "Fox.glb", "quaternius/Spider.glb"}) {
    Compiled c = compile("cmu_01_01.bvh", target);
    const Status s = validate(c.plan);
    EXPECT_TRUE(s.ok()) << target << ": " << (s.ok() ? "" : s.error().what());
  }
}

// Each corruption is one table out of step with the rest: validate() names it, retarget_clip and
// compile-time users refuse the plan instead of reading out of bounds.
TEST(Plan, ValidateRefusesEveryInconsistentTable) {
  const Compiled c = compile("cmu_01_01.bvh", "RobotExpressive.glb");
  ASSERT_FALSE(c.plan.controls.empty());
  ASSERT_FALSE(c.plan.ik_chains.empty());
  const DenseClip frames = sample_dense_at_rate(c.source->character.skeleton, c.source->character.clips[0], 4.0f);
  struct Corruption {
    const char* what;
    void (*apply)(RetargetPlan&);
  };
  const Corruption corruptions[] = {
      {"source parents short", [](RetargetPlan& p) { p.source_parents.pop_back(); }},
      {"driver out of range", [](RetargetPlan& p) { p.driver[1] = p.source_joints; }},
      {"parent after child", [](RetargetPlan& p) { p.target_parents[1] = 5; }},
      {"subtree table short", [](RetargetPlan& p) { p.target_subtree_last.pop_back(); }},
      {"subtree past the end", [](RetargetPlan& p) { p.target_subtree_last[0] = p.target_joints; }},
      {"world-late table short", [](RetargetPlan& p) { p.target_world_late.clear(); }},
      {"IK chain past ik_joints", [](RetargetPlan& p) { p.ik_chains[0].count = static_cast<int>(p.ik_joints.size()) + 1; }},
      {"IK joint out of range", [](RetargetPlan& p) { p.ik_joints[0] = -1; }},
      {"anchor left on auto", [](RetargetPlan& p) { p.ik_chains[0].anchor = Anchor::kAuto; }},
      {"virtual control out of range", [](RetargetPlan& p) { p.ik_chains[0].virtual_control = 1000; }},
      {"control limb out of range", [](RetargetPlan& p) { p.controls[0].limb = p.target_joints; }},
      {"foot out of range", [](RetargetPlan& p) { p.target_feet.push_back(p.target_joints); }},
      {"pelvis out of range", [](RetargetPlan& p) { p.source_pelvis = -1; }},
      {"no ancestor", [](RetargetPlan& p) { p.target_ancestor.clear(); }},
  };
  for (const Corruption& k : corruptions) {
    RetargetPlan p = c.plan;
    k.apply(p);
    const Status s = validate(p);
    ASSERT_FALSE(s.ok()) << k.what;
    EXPECT_EQ(s.error().code(), ErrorCode::kInvalidPlan) << k.what;
    EXPECT_EQ(std::string(s.error().what()).rfind("RetargetPlan: ", 0), 0u) << s.error().what();
    const Result<DenseClip> out = retarget_clip(p, frames);
    EXPECT_FALSE(out.ok()) << k.what;
  }
}

TEST(Plan, EntryPointsCheckSpanSizesAndScratch) {
  const Compiled c = compile("cmu_01_01.bvh", "rigify_human.glb");
  const DenseClip frames = sample_dense_at_rate(c.source->character.skeleton, c.source->character.clips[0], 4.0f);
  FrameScratch unreserved;
  std::vector<Transform> out(c.plan.target_joints);
  Status s = retarget_frame(c.plan, frames.frame(0), frames.ancestor_world[0], out, unreserved);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code(), ErrorCode::kInvalidArgument);
  FrameScratch scratch;
  scratch.reserve(c.plan);
  std::vector<Transform> short_out(c.plan.target_joints - 1);
  s = retarget_frame(c.plan, frames.frame(0), frames.ancestor_world[0], short_out, scratch);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.error().what()).find("target transforms"), std::string::npos) << s.error().what();
  const std::span<const Transform> short_source = frames.frame(0).subspan(1);
  EXPECT_FALSE(retarget_frame(c.plan, short_source, frames.ancestor_world[0], out, scratch).ok());
  EXPECT_TRUE(retarget_frame(c.plan, frames.frame(0), frames.ancestor_world[0], out, scratch).ok());

  DenseClip wrong = frames;
  wrong.joints += 1;
  Result<DenseClip> r = retarget_clip(c.plan, wrong);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code(), ErrorCode::kInvalidArgument);
  wrong = frames;
  wrong.times.pop_back();
  EXPECT_FALSE(retarget_clip(c.plan, wrong).ok());
  EXPECT_TRUE(retarget_clip(c.plan, frames).ok());
}

TEST(Plan, CompilePlanReturnsAnErrorForAMappingThatDoesNotFit) {
  const auto s = testing::load("cmu_01_01.bvh");
  const auto t = testing::load("rigify_human.glb");
  ChainMapping m = match_chains(s->rig, t->rig);
  m.pairs.pop_back();
  const Result<RetargetPlan> plan = compile_plan(s->rig, t->rig, m, {});
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(plan.error().code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(std::string(plan.error().what()).find("target chains"), std::string::npos);
}

// Every leg stands (foot contact), matched or not, bipeds and quadrupeds alike: the feet are each
// leg's ankle or IK paw (past a digitigrade hock), never a tail that rests on the ground (the Apatosaurus's). Before the leg
// rule measured a leg's lowest point against its own descent, no animal had a foot (IK paws stand
// at 0.08-0.10 of height) and no creature pair was grounded.
TEST(Plan, EveryLegOfEveryCharacterStands) {
  const std::pair<const char*, std::vector<std::string>> characters[] = {
      {"cesiumman/CesiumMan.gltf", {"leg_joint_L_3", "leg_joint_R_3"}},
      {"rigify_human.glb", {"foot.L", "foot.R"}},
      {"RobotExpressive.glb", {"Foot.L", "Foot.R"}},
      {"kaykit_mannequin/manny_med_mod.gltf", {"foot.l", "foot.r"}},
      // The Fox's hind feet are its paws (Foot02), not the hocks above them (Foot01, 0.25 of height
      // up, in the lowest third of the leg's descent): a steep metatarsus is still leg.
      {"Fox.glb", {"b_LeftHand_011", "b_RightHand_08", "b_LeftFoot02_018", "b_RightFoot02_022"}},
      {"quaternius/Wolf.glb", {"IKFrontLeg.L", "IKFrontLeg.R", "IKBackLeg.L", "IKBackLeg.R"}},
      {"quaternius/Horse.glb", {"IKFrontLeg.L", "IKFrontLeg.R", "IKBackLeg.L", "IKBackLeg.R"}},
      {"quaternius/Stag.glb", {"IKFrontLeg.L", "IKFrontLeg.R", "IKBackLeg.L", "IKBackLeg.R"}},
      {"quaternius/Apatosaurus.glb", {"FrontFoot.L", "FrontFoot.R", "BackFoot.L", "BackFoot.R"}},
      {"quaternius/Trex.glb", {"BackFoot.L", "BackFoot.R"}},
      {"quaternius/George.glb", {"FootBack.L", "FootBack.R"}},
  };
  for (const auto& [file, want] : characters) {
    Compiled c = compile("cmu_01_01.bvh", file);
    std::vector<std::string> feet;
    for (int j : c.plan.target_feet) feet.push_back(c.target->character.skeleton.names[j]);
    std::vector<std::string> sorted_want = want;
    std::sort(feet.begin(), feet.end());
    std::sort(sorted_want.begin(), sorted_want.end());
    EXPECT_EQ(feet, sorted_want) << file;
    EXPECT_TRUE(c.plan.root_rules.foot_contact) << file;
  }
}

}  // namespace
}  // namespace chainshift
