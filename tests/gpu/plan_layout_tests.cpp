// The packed plan (shaders/plan_layout.h, shared by src/gpu/plan_pack.cpp and retarget.comp):
// real plans packed and read back field by field through the same layout. No device needed.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "../loaded_rig.h"
#include "../retarget_util.h"
#include "chainshift/retarget.h"
#include "plan_layout.h"
#include "plan_pack.h"

namespace chainshift {
namespace {

void expect_same_quats(const std::vector<glm::quat>& a, const std::vector<glm::quat>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k], b[k]) << what << " " << k;
}

// Every field pack_plan writes, compared exactly (the values are copied, never recomputed).
void expect_packed_fields_equal(const RetargetPlan& p, const RetargetPlan& u) {
  EXPECT_EQ(u.source_joints, p.source_joints);
  EXPECT_EQ(u.target_joints, p.target_joints);
  EXPECT_EQ(u.source_pelvis, p.source_pelvis);
  EXPECT_EQ(u.target_pelvis, p.target_pelvis);
  EXPECT_EQ(u.same_rig, p.same_rig);
  EXPECT_EQ(u.root_rules.foot_contact, p.root_rules.foot_contact);
  EXPECT_EQ(u.root_rules.in_place, p.root_rules.in_place);
  EXPECT_EQ(u.root_rules.horizontal_scale, p.root_rules.horizontal_scale);
  EXPECT_EQ(u.root_rules.vertical_scale, p.root_rules.vertical_scale);
  EXPECT_EQ(u.source_to_target, p.source_to_target);
  EXPECT_EQ(u.source_origin, p.source_origin);
  EXPECT_EQ(u.target_origin, p.target_origin);
  EXPECT_EQ(u.height_ratio, p.height_ratio);
  EXPECT_EQ(u.pelvis_ratio, p.pelvis_ratio);
  EXPECT_EQ(u.source_pelvis_rest, p.source_pelvis_rest);
  EXPECT_EQ(u.target_pelvis_rest, p.target_pelvis_rest);
  EXPECT_EQ(u.source_floor, p.source_floor);
  EXPECT_EQ(u.target_floor, p.target_floor);
  EXPECT_EQ(u.source_up, p.source_up);
  EXPECT_EQ(u.target_up, p.target_up);
  EXPECT_EQ(u.target_ancestor, p.target_ancestor);
  EXPECT_EQ(u.pelvis_roll_scale, p.pelvis_roll_scale);
  EXPECT_EQ(u.pelvis_hip_line, p.pelvis_hip_line);
  EXPECT_EQ(u.source_parents, p.source_parents);
  expect_same_quats(u.source_bind_inverse, p.source_bind_inverse, "source_bind_inverse");
  EXPECT_EQ(u.source_rest_translation, p.source_rest_translation);
  EXPECT_EQ(u.target_parents, p.target_parents);
  EXPECT_EQ(u.driver, p.driver);
  EXPECT_EQ(u.chord_to, p.chord_to);
  EXPECT_EQ(u.chord_from_next, p.chord_from_next);
  EXPECT_EQ(u.chord_to_next, p.chord_to_next);
  EXPECT_EQ(u.chord_from_t, p.chord_from_t);
  EXPECT_EQ(u.chord_to_t, p.chord_to_t);
  EXPECT_EQ(u.target_preorder, p.target_preorder);
  EXPECT_EQ(u.target_preorder_end, p.target_preorder_end);
  EXPECT_EQ(u.target_subtree_last, p.target_subtree_last);
  EXPECT_EQ(u.target_world_late, p.target_world_late);
  EXPECT_EQ(u.target_world_used, p.target_world_used);
  EXPECT_EQ(u.source_fk_joints, p.source_fk_joints);
  ASSERT_EQ(u.target_rest_local.size(), p.target_rest_local.size());
  for (size_t j = 0; j < p.target_rest_local.size(); ++j) {
    EXPECT_EQ(u.target_rest_local[j].translation, p.target_rest_local[j].translation) << j;
    EXPECT_EQ(u.target_rest_local[j].rotation, p.target_rest_local[j].rotation) << j;
    EXPECT_EQ(u.target_rest_local[j].scale, p.target_rest_local[j].scale) << j;
  }
  EXPECT_EQ(u.chord_rest, p.chord_rest);
  expect_same_quats(u.post, p.post, "post");
  // The chains that solve, in order (the kernel runs no other).
  std::vector<const RetargetPlan::IkChain*> solving;
  for (const auto& c : p.ik_chains)
    if (c.solve) solving.push_back(&c);
  ASSERT_EQ(u.ik_chains.size(), solving.size());
  for (size_t c = 0; c < solving.size(); ++c) {
    const auto &a = u.ik_chains[c], &b = *solving[c];
    SCOPED_TRACE(b.name);
    EXPECT_EQ(a.first, b.first);
    EXPECT_EQ(a.count, b.count);
    EXPECT_EQ(a.source_root, b.source_root);
    EXPECT_EQ(a.source_end, b.source_end);
    EXPECT_EQ(a.virtual_control, b.virtual_control);
    EXPECT_EQ(a.solve, b.solve);
    EXPECT_EQ(a.solver, b.solver);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.tolerance, b.tolerance);
    EXPECT_EQ(a.d, b.d);
    EXPECT_EQ(a.anchor, b.anchor);
    EXPECT_EQ(a.length_ratio, b.length_ratio);
    EXPECT_EQ(a.source_end_rest_height, b.source_end_rest_height);
    EXPECT_EQ(a.target_end_rest_height, b.target_end_rest_height);
    EXPECT_EQ(a.toe_floor, b.toe_floor);
    if (b.toe_floor) {
      EXPECT_EQ(a.target_toe, b.target_toe);
      EXPECT_EQ(a.source_toe, b.source_toe);
      EXPECT_EQ(a.source_toe_ground, b.source_toe_ground);
      EXPECT_EQ(a.target_toe_rest_height, b.target_toe_rest_height);
    }
  }
  ASSERT_EQ(u.controls.size(), p.controls.size());
  for (size_t c = 0; c < p.controls.size(); ++c) {
    EXPECT_EQ(u.controls[c].joint, p.controls[c].joint);
    EXPECT_EQ(u.controls[c].limb, p.controls[c].limb);
    EXPECT_EQ(u.controls[c].rest_relative, p.controls[c].rest_relative);
  }
  // Every packed chain's joints, at the plan's indices.
  for (const auto& c : u.ik_chains)
    for (int q = 0; q < c.count; ++q) EXPECT_EQ(u.ik_joints[c.first + q], p.ik_joints[c.first + q]);
  EXPECT_EQ(u.source_feet, p.source_feet);
  EXPECT_EQ(u.target_feet, p.target_feet);
  EXPECT_EQ(u.source_foot_rest, p.source_foot_rest);
  EXPECT_EQ(u.target_foot_rest, p.target_foot_rest);
}

struct Pair {
  const char *source, *target, *reference;
};

// Plans of real pairs under settings that reach every coded field: each anchor, each solver, IK on
// and off, root motion scaled and in place, foot contact off; several plans in one table.
TEST(PlanLayout, RealPlansPackAndReadBackFieldByField) {
  const Pair pairs[] = {{"cmu_01_01.bvh", "rigify_human.glb", ""},
                        {"cmu_01_01.bvh", "RobotExpressive.glb", ""},  // control joints, virtual ends
                        {"cesiumman_walk.bvh", "cesiumman/CesiumMan.gltf", ""},  // one rig in two files
                        {"KayKit_Rig_Medium_MovementBasic.glb", "quaternius/Wolf.glb", "kaykit_mannequin/manny_med_mod.gltf"}};
  gpu::PlanTables tables;
  std::vector<std::pair<RetargetPlan, int>> packed;
  int variant = 0;
  for (const Pair& p : pairs) {
    const auto s = testing::load(p.source, p.reference);
    const auto t = testing::load(p.target);
    const ChainMapping m = match_chains(s->rig, t->rig);
    RetargetSettings st;
    const RetargetPlan compiled = compile_plan(s->rig, t->rig, m, st, &s->character.clips[0]).take();
    for (int k = 0; k < 4; ++k, ++variant) {
      RetargetSettings v;
      v.defaults.ik = k == 3 ? IkMode::kOff : IkMode::kOn;
      v.defaults.solver = static_cast<Solver>(k % 3);
      v.defaults.anchor = static_cast<Anchor>(k);  // kAuto (contact), kRelative, kWorld, kFloor
      v.defaults.d = 0.25f * static_cast<float>(k);
      v.defaults.iterations = 3 + k;
      v.defaults.tolerance = 1e-3f * static_cast<float>(k + 1);
      v.root.in_place = k % 2 == 1;
      v.root.horizontal_scale = 0.5f + 0.1f * static_cast<float>(k);
      v.root.vertical_scale = 1.5f - 0.1f * static_cast<float>(k);
      v.root.foot_contact = k != 2;
      const RetargetPlan plan = testing::with_settings(compiled, v);
      ASSERT_TRUE(validate(plan).ok()) << validate(plan).error().what();
      packed.push_back({plan, gpu::pack_plan(plan, tables)});
    }
  }
  for (const auto& [plan, header] : packed) expect_packed_fields_equal(plan, gpu::unpack_plan(tables, header));
  // The codes the kernel branches on are the layout's.
  EXPECT_EQ(gpu::anchor_code(Anchor::kAuto), CS_ANCHOR_CONTACT);
  EXPECT_EQ(gpu::anchor_code(Anchor::kContact), CS_ANCHOR_CONTACT);
  EXPECT_EQ(gpu::anchor_code(Anchor::kRelative), CS_ANCHOR_RELATIVE);
  EXPECT_EQ(gpu::anchor_code(Anchor::kWorld), CS_ANCHOR_WORLD);
  EXPECT_EQ(gpu::anchor_code(Anchor::kFloor), CS_ANCHOR_FLOOR);
  EXPECT_EQ(gpu::solver_code(Solver::kJacobian), CS_SOLVER_JACOBIAN);
  // A robot's plan has controls and a foot-contact flag; the same-rig plan has the same-rig flag.
  EXPECT_FALSE(packed[4].first.controls.empty());
  EXPECT_TRUE(packed[8].first.same_rig);
  EXPECT_NE(tables.i[packed[8].second + CS_H_SIZES].x & CS_FLAG_SAME_RIG, 0);
}

}  // namespace
}  // namespace chainshift
