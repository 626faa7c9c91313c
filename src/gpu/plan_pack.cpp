#include "plan_pack.h"

#include <algorithm>

#include "plan_layout.h"

namespace chainshift::gpu {

namespace {

glm::vec4 q4(const glm::quat& q) { return {q.x, q.y, q.z, q.w}; }
glm::quat quat(const glm::vec4& v) { return glm::quat(v.w, v.x, v.y, v.z); }

// Four values per record.
template <class Record, class T>
void push_packed(std::vector<Record>& out, const std::vector<T>& values) {
  for (size_t k = 0; k < values.size(); k += 4) {
    Record v(0);
    for (size_t c = 0; c < 4 && k + c < values.size(); ++c) v[static_cast<int>(c)] = values[k + c];
    out.push_back(v);
  }
}

template <class T, class Record>
std::vector<T> read_packed(const std::vector<Record>& in, int base, int count) {
  std::vector<T> out(count);
  for (int k = 0; k < count; ++k) out[k] = in[base + (k >> 2)][k & 3];
  return out;
}

int size(const std::vector<glm::vec4>& v) { return static_cast<int>(v.size()); }
int size(const std::vector<glm::ivec4>& v) { return static_cast<int>(v.size()); }

}  // namespace

int anchor_code(Anchor anchor) {
  switch (anchor) {
    case Anchor::kWorld: return CS_ANCHOR_WORLD;
    case Anchor::kFloor: return CS_ANCHOR_FLOOR;
    case Anchor::kAuto:  // apply_settings resolves kAuto to kContact
    case Anchor::kContact: return CS_ANCHOR_CONTACT;
    case Anchor::kRelative: break;
  }
  return CS_ANCHOR_RELATIVE;
}

int solver_code(Solver solver) {
  switch (solver) {
    case Solver::kCcd: return CS_SOLVER_CCD;
    case Solver::kJacobian: return CS_SOLVER_JACOBIAN;
    case Solver::kFabrik: break;
  }
  return CS_SOLVER_FABRIK;
}

int pack_plan(const RetargetPlan& plan, PlanTables& t) {
  const int ns = plan.source_joints, nt = plan.target_joints;
  const int header = size(t.i);
  t.i.resize(t.i.size() + CS_HEADER_SLOTS, glm::ivec4(0));

  const int fh = size(t.f);
  t.f.resize(t.f.size() + CS_FLOAT_HEADER_SLOTS);
  t.f[fh + CS_F_SOURCE_TO_TARGET] = q4(plan.source_to_target);
  t.f[fh + CS_F_SOURCE_ORIGIN] = glm::vec4(plan.source_origin, plan.height_ratio);
  t.f[fh + CS_F_TARGET_ORIGIN] = glm::vec4(plan.target_origin, plan.pelvis_ratio);
  t.f[fh + CS_F_SOURCE_PELVIS] = glm::vec4(plan.source_pelvis_rest, plan.source_floor);
  t.f[fh + CS_F_TARGET_PELVIS] = glm::vec4(plan.target_pelvis_rest, plan.target_floor);
  t.f[fh + CS_F_SOURCE_UP] = glm::vec4(plan.source_up, plan.root_rules.horizontal_scale);
  t.f[fh + CS_F_TARGET_UP] = glm::vec4(plan.target_up, plan.root_rules.vertical_scale);
  for (int c = 0; c < 4; ++c) t.f[fh + CS_F_TARGET_ANCESTOR + c] = plan.target_ancestor[0][c];
  t.f[fh + CS_F_HIP_LINE] = glm::vec4(plan.pelvis_hip_line, plan.pelvis_roll_scale);

  const int source_i = size(t.i);
  std::vector<int> fk_used(ns, 0);
  for (int j : plan.source_fk_joints) fk_used[j] = 1;
  for (int j = 0; j < ns; ++j) t.i.push_back(glm::ivec4(plan.source_parents[j], fk_used[j], 0, 0));
  const int source_f = size(t.f);
  for (int j = 0; j < ns; ++j) {
    t.f.push_back(q4(plan.source_bind_inverse[j]));
    t.f.push_back(glm::vec4(plan.source_rest_translation[j], 0.0f));
  }
  const int target_i = size(t.i);
  for (int j = 0; j < nt; ++j) {
    t.i.push_back(glm::ivec4(plan.target_parents[j], plan.driver[j], plan.chord_to[j], plan.target_preorder[j]));
    t.i.push_back(glm::ivec4(plan.target_preorder_end[j], plan.target_subtree_last[j], plan.target_world_late[j],
                             plan.target_world_used[j]));
    t.i.push_back(glm::ivec4(plan.chord_from_next[j], plan.chord_to_next[j], 0, 0));
  }
  const int target_f = size(t.f);
  for (int j = 0; j < nt; ++j) {
    const Transform& r = plan.target_rest_local[j];
    t.f.push_back(glm::vec4(r.translation, plan.chord_from_t[j]));
    t.f.push_back(q4(r.rotation));
    t.f.push_back(glm::vec4(r.scale, 0.0f));
    t.f.push_back(glm::vec4(plan.chord_rest[j], plan.chord_to_t[j]));
    t.f.push_back(q4(plan.post[j]));
  }
  // The chains that solve, in the plan's order: the others cost the kernel a loop iteration per
  // frame for nothing (rigify's imitation ran at 0.65x with every chain packed and skipped).
  std::vector<const RetargetPlan::IkChain*> solving;
  for (const auto& c : plan.ik_chains)
    if (c.solve) solving.push_back(&c);
  const int chain_i = size(t.i);
  for (const auto* chain : solving) {
    const auto& c = *chain;
    t.i.push_back(glm::ivec4(c.first, c.count, c.source_root, c.source_end));
    t.i.push_back(glm::ivec4(c.virtual_control, c.iterations, anchor_code(c.anchor), c.solve ? 1 : 0));
    t.i.push_back(glm::ivec4(solver_code(c.solver), c.toe_floor ? c.target_toe : -1, c.toe_floor ? c.source_toe : -1, 0));
  }
  const int chain_f = size(t.f);
  for (const auto* chain : solving) {
    const auto& c = *chain;
    t.f.push_back(glm::vec4(c.length_ratio, c.source_end_rest_height, c.target_end_rest_height, c.d));
    t.f.push_back(glm::vec4(c.tolerance, c.source_toe_ground, c.target_toe_rest_height, 0.0f));
  }
  const int control_i = size(t.i);
  for (const auto& c : plan.controls) t.i.push_back(glm::ivec4(c.joint, c.limb, 0, 0));
  const int control_f = size(t.f);
  for (const auto& c : plan.controls)
    for (int k = 0; k < 4; ++k) t.f.push_back(c.rest_relative[k]);
  const int ik_joint_i = size(t.i);
  push_packed(t.i, plan.ik_joints);
  const int source_feet_i = size(t.i);
  push_packed(t.i, plan.source_feet);
  const int target_feet_i = size(t.i);
  push_packed(t.i, plan.target_feet);
  const int source_foot_rest_f = size(t.f);
  push_packed(t.f, plan.source_foot_rest);
  const int target_foot_rest_f = size(t.f);
  push_packed(t.f, plan.target_foot_rest);

  const int flags = (plan.same_rig ? CS_FLAG_SAME_RIG : 0) | (plan.root_rules.in_place ? CS_FLAG_IN_PLACE : 0) |
                    (plan.root_rules.foot_contact ? CS_FLAG_FOOT_CONTACT : 0);
  t.i[header + CS_H_COUNTS] = {ns, nt, plan.target_pelvis, plan.source_pelvis};
  t.i[header + CS_H_SIZES] = {flags, static_cast<int>(solving.size()), static_cast<int>(plan.controls.size()),
                              static_cast<int>(plan.source_feet.size())};
  t.i[header + CS_H_BASE0] = {static_cast<int>(plan.target_feet.size()), fh, source_i, target_i};
  t.i[header + CS_H_BASE1] = {chain_i, control_i, ik_joint_i, source_feet_i};
  t.i[header + CS_H_BASE2] = {target_feet_i, source_f, target_f, chain_f};
  t.i[header + CS_H_BASE3] = {control_f, source_foot_rest_f, target_foot_rest_f, 0};
  return header;
}

RetargetPlan unpack_plan(const PlanTables& t, int header) {
  RetargetPlan p;
  const glm::ivec4 counts = t.i[header + CS_H_COUNTS], sizes = t.i[header + CS_H_SIZES];
  const glm::ivec4 b0 = t.i[header + CS_H_BASE0], b1 = t.i[header + CS_H_BASE1], b2 = t.i[header + CS_H_BASE2],
                   b3 = t.i[header + CS_H_BASE3];
  const int ns = counts.x, nt = counts.y;
  p.source_joints = ns, p.target_joints = nt, p.target_pelvis = counts.z, p.source_pelvis = counts.w;
  p.same_rig = (sizes.x & CS_FLAG_SAME_RIG) != 0;
  p.root_rules.in_place = (sizes.x & CS_FLAG_IN_PLACE) != 0;
  p.root_rules.foot_contact = (sizes.x & CS_FLAG_FOOT_CONTACT) != 0;
  const int chains = sizes.y, controls = sizes.z, source_feet = sizes.w, target_feet = b0.x;
  const int fh = b0.y, source_i = b0.z, target_i = b0.w;
  const int chain_i = b1.x, control_i = b1.y, ik_joint_i = b1.z, source_feet_i = b1.w;
  const int target_feet_i = b2.x, source_f = b2.y, target_f = b2.z, chain_f = b2.w, control_f = b3.x;

  p.source_to_target = quat(t.f[fh + CS_F_SOURCE_TO_TARGET]);
  p.source_origin = glm::vec3(t.f[fh + CS_F_SOURCE_ORIGIN]), p.height_ratio = t.f[fh + CS_F_SOURCE_ORIGIN].w;
  p.target_origin = glm::vec3(t.f[fh + CS_F_TARGET_ORIGIN]), p.pelvis_ratio = t.f[fh + CS_F_TARGET_ORIGIN].w;
  p.source_pelvis_rest = glm::vec3(t.f[fh + CS_F_SOURCE_PELVIS]), p.source_floor = t.f[fh + CS_F_SOURCE_PELVIS].w;
  p.target_pelvis_rest = glm::vec3(t.f[fh + CS_F_TARGET_PELVIS]), p.target_floor = t.f[fh + CS_F_TARGET_PELVIS].w;
  p.source_up = glm::vec3(t.f[fh + CS_F_SOURCE_UP]), p.root_rules.horizontal_scale = t.f[fh + CS_F_SOURCE_UP].w;
  p.target_up = glm::vec3(t.f[fh + CS_F_TARGET_UP]), p.root_rules.vertical_scale = t.f[fh + CS_F_TARGET_UP].w;
  glm::mat4 ancestor;
  for (int c = 0; c < 4; ++c) ancestor[c] = t.f[fh + CS_F_TARGET_ANCESTOR + c];
  p.target_ancestor = {ancestor};
  p.pelvis_hip_line = glm::vec3(t.f[fh + CS_F_HIP_LINE]), p.pelvis_roll_scale = t.f[fh + CS_F_HIP_LINE].w;

  for (int j = 0; j < ns; ++j) {
    p.source_parents.push_back(t.i[source_i + CS_SOURCE_I_SLOTS * j].x);
    if (t.i[source_i + CS_SOURCE_I_SLOTS * j].y != 0) p.source_fk_joints.push_back(j);
    p.source_bind_inverse.push_back(quat(t.f[source_f + CS_SOURCE_F_SLOTS * j]));
    p.source_rest_translation.push_back(glm::vec3(t.f[source_f + CS_SOURCE_F_SLOTS * j + 1]));
  }
  for (int j = 0; j < nt; ++j) {
    const glm::ivec4 a = t.i[target_i + CS_TARGET_I_SLOTS * j], b = t.i[target_i + CS_TARGET_I_SLOTS * j + 1];
    p.target_parents.push_back(a.x), p.driver.push_back(a.y), p.chord_to.push_back(a.z), p.target_preorder.push_back(a.w);
    p.target_preorder_end.push_back(b.x), p.target_subtree_last.push_back(b.y);
    p.target_world_late.push_back(static_cast<std::uint8_t>(b.z));
    p.target_world_used.push_back(static_cast<std::uint8_t>(b.w));
    const glm::ivec4 c = t.i[target_i + CS_TARGET_I_SLOTS * j + 2];
    p.chord_from_next.push_back(c.x), p.chord_to_next.push_back(c.y);
    const int f = target_f + CS_TARGET_F_SLOTS * j;
    p.target_rest_local.push_back({glm::vec3(t.f[f]), quat(t.f[f + 1]), glm::vec3(t.f[f + 2])});
    p.chord_from_t.push_back(t.f[f].w), p.chord_to_t.push_back(t.f[f + 3].w);
    p.chord_rest.push_back(glm::vec3(t.f[f + 3]));
    p.post.push_back(quat(t.f[f + 4]));
  }
  int ik_joint_count = 0;
  for (int c = 0; c < chains; ++c) {
    const glm::ivec4 a = t.i[chain_i + CS_CHAIN_I_SLOTS * c], b = t.i[chain_i + CS_CHAIN_I_SLOTS * c + 1],
                     s = t.i[chain_i + CS_CHAIN_I_SLOTS * c + 2];
    const glm::vec4 fa = t.f[chain_f + CS_CHAIN_F_SLOTS * c], fb = t.f[chain_f + CS_CHAIN_F_SLOTS * c + 1];
    RetargetPlan::IkChain chain;
    chain.first = a.x, chain.count = a.y, chain.source_root = a.z, chain.source_end = a.w;
    chain.virtual_control = b.x, chain.iterations = b.y, chain.solve = b.w != 0;
    chain.anchor = b.z == CS_ANCHOR_WORLD ? Anchor::kWorld : b.z == CS_ANCHOR_FLOOR ? Anchor::kFloor : b.z == CS_ANCHOR_CONTACT ? Anchor::kContact : Anchor::kRelative;
    chain.solver = s.x == CS_SOLVER_CCD ? Solver::kCcd : s.x == CS_SOLVER_JACOBIAN ? Solver::kJacobian : Solver::kFabrik;
    chain.length_ratio = fa.x, chain.source_end_rest_height = fa.y, chain.target_end_rest_height = fa.z, chain.d = fa.w;
    chain.tolerance = fb.x;
    chain.toe_floor = s.y >= 0;
    chain.target_toe = s.y, chain.source_toe = s.z;
    chain.source_toe_ground = fb.y, chain.target_toe_rest_height = fb.z;
    ik_joint_count = std::max(ik_joint_count, chain.first + chain.count);
    p.ik_chains.push_back(chain);
  }
  for (int c = 0; c < controls; ++c) {
    RetargetPlan::Control control;
    control.joint = t.i[control_i + CS_CONTROL_I_SLOTS * c].x;
    control.limb = t.i[control_i + CS_CONTROL_I_SLOTS * c].y;
    for (int k = 0; k < 4; ++k) control.rest_relative[k] = t.f[control_f + CS_CONTROL_F_SLOTS * c + k];
    p.controls.push_back(control);
  }
  p.ik_joints = read_packed<int>(t.i, ik_joint_i, ik_joint_count);
  p.source_feet = read_packed<int>(t.i, source_feet_i, source_feet);
  p.target_feet = read_packed<int>(t.i, target_feet_i, target_feet);
  p.source_foot_rest = read_packed<float>(t.f, b3.y, source_feet);
  p.target_foot_rest = read_packed<float>(t.f, b3.z, target_feet);
  return p;
}

}  // namespace chainshift::gpu
