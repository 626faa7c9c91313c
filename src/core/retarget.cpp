// The per-frame routine (METHOD §6) on the CPU: source FK, root transfer, imitation with target FK,
// chain-goal scaling, IK per chain, control joints, target local TRS.
#include <algorithm>
#include <cmath>
#include <thread>

#include <glm/gtc/quaternion.hpp>

#include "chainshift/retarget.h"

namespace chainshift {

namespace {

inline glm::vec3 pos(const glm::mat4& m) { return glm::vec3(m[3]); }

inline glm::quat rot(const glm::mat4& m) {
  glm::mat3 r(m);
  r[0] = glm::normalize(r[0]);
  r[1] = glm::normalize(r[1]);
  r[2] = glm::normalize(r[2]);
  return glm::normalize(glm::quat_cast(r));
}

inline const glm::mat4& parent_world(const RetargetPlan& plan, const std::vector<glm::mat4>& world, int j) {
  const int p = plan.target_parents[j];
  return p >= 0 ? world[p] : plan.target_ancestor[0];
}

// Refreshes the world transforms of every joint after `from` whose parent changed (parents are
// stored first, so one forward pass over the tail suffices).
void refresh_below(const RetargetPlan& plan, std::span<const Transform> local, std::vector<glm::mat4>& world, int from,
                   std::vector<std::uint8_t>* dirty_buffer = nullptr) {
  (void)dirty_buffer;
  const int n = plan.target_joints;
  // Depth-first storage keeps a subtree contiguous: stop at the first joint outside it.
  for (int j = from + 1; j < n; ++j) {
    int p = plan.target_parents[j];
    bool inside = false;
    for (; p >= from; p = plan.target_parents[p])
      if (p == from) {
        inside = true;
        break;
      }
    if (!inside) continue;
    world[j] = world[plan.target_parents[j]] * local[j].matrix();
  }
}

}  // namespace

void FrameScratch::reserve(const RetargetPlan& plan) {
  source_world.resize(plan.source_joints);
  target_world.resize(plan.target_joints);
  size_t longest = 0;
  for (const auto& c : plan.ik_chains) longest = std::max(longest, static_cast<size_t>(c.count));
  points.resize(longest);
  lengths.resize(longest);
  world_rotation.resize(plan.target_joints);
}

void retarget_frame(const RetargetPlan& plan, const RetargetSettings& settings, std::span<const Transform> source_local,
                    const glm::mat4& source_ancestor, std::span<Transform> out, FrameScratch& sc) {
  std::vector<glm::mat4>& sw = sc.source_world;
  std::vector<glm::mat4>& tw = sc.target_world;
  // Source FK.
  for (int j = 0; j < plan.source_joints; ++j) {
    const int p = plan.source_parents[j];
    sw[j] = (p >= 0 ? sw[p] : source_ancestor) * source_local[j].matrix();
  }
  const glm::quat M = plan.source_to_target;
  // Imitation with target FK; the root (pelvis translation) first.
  for (int j = 0; j < plan.target_joints; ++j) {
    Transform L = plan.target_rest_local[j];
    const glm::mat4& pw = parent_world(plan, tw, j);
    const int d = plan.driver[j];
    if (d >= 0) {
      glm::quat delta = rot(sw[d]) * plan.source_bind_inverse[d];
      const int c = plan.chord_to[j];
      if (c >= 0) delta = shortest_arc(delta * plan.chord_rest[j], pos(sw[c]) - pos(sw[d])) * delta;
      const glm::quat world_rotation = M * delta * plan.post[j];
      L.rotation = glm::normalize(glm::inverse(rot(pw)) * world_rotation);
      if (plan.same_rig && plan.source_parents[d] >= 0) {
        const glm::vec3 offset = source_local[d].translation - plan.source_rest_translation[d];
        const glm::vec3 world_offset = glm::mat3(sw[plan.source_parents[d]]) * offset;
        L.translation += glm::inverse(glm::mat3(pw)) * ((M * world_offset) * plan.height_ratio);
      }
    }
    if (j == plan.target_pelvis) {
      const RootMotionSettings& rm = settings.root;
      const glm::vec3 ps = pos(sw[plan.source_pelvis]);
      glm::vec3 disp = ps - plan.source_pelvis_rest;
      disp -= plan.source_up * glm::dot(disp, plan.source_up);
      const float h = glm::dot(ps, plan.source_up) - plan.source_floor;
      glm::vec3 p = plan.target_pelvis_rest - plan.target_up * glm::dot(plan.target_pelvis_rest, plan.target_up);
      if (!rm.in_place) p += (M * disp) * (plan.pelvis_ratio * rm.horizontal_scale);
      p += plan.target_up * (plan.target_floor + h * plan.pelvis_ratio * rm.vertical_scale);
      L.translation = glm::vec3(glm::inverse(pw) * glm::vec4(p, 1.0f));
    }
    out[j] = L;
    tw[j] = pw * L.matrix();
  }
  // Control joints follow their limbs (before the feet are measured: the robot's feet are controls).
  auto follow_controls = [&] {
    for (const auto& c : plan.controls) {
      const glm::mat4 want = tw[c.limb] * c.rest_relative;
      const glm::mat4& pw = parent_world(plan, tw, c.joint);
      out[c.joint] = Transform::from_matrix(glm::inverse(pw) * want);
      tw[c.joint] = pw * out[c.joint].matrix();
      refresh_below(plan, out, tw, c.joint);
    }
  };
  if (settings.root.foot_contact && !plan.same_rig && !plan.target_feet.empty() && !plan.source_feet.empty()) {
    follow_controls();
    float s_low = 3.4e38f, t_low = 3.4e38f;
    for (int j : plan.source_feet) s_low = std::min(s_low, glm::dot(pos(sw[j]), plan.source_up));
    for (int j : plan.target_feet) t_low = std::min(t_low, glm::dot(pos(tw[j]), plan.target_up));
    const float want = plan.target_floor + (s_low - plan.source_floor) * plan.pelvis_ratio * settings.root.vertical_scale;
    const int pj = plan.target_pelvis;
    const glm::mat4& pw = parent_world(plan, tw, pj);
    const glm::vec3 shift = plan.target_up * (want - t_low);
    out[pj].translation += glm::vec3(glm::inverse(pw) * glm::vec4(shift, 0.0f));
    tw[pj] = pw * out[pj].matrix();
    refresh_below(plan, out, tw, pj);
  }
  // Chain-goal scaling and IK, chains in hierarchy order.
  for (const RetargetPlan::IkChain& chain : plan.ik_chains) {
    const ChainSettings& cs = settings.for_chain(chain.name);
    // Auto: the legs, except between two files of one rig, where imitation is already exact.
    if (cs.ik == IkMode::kOff || (cs.ik == IkMode::kAuto && (!chain.leg || plan.same_rig))) continue;
    const int* nodes = plan.ik_joints.data() + chain.first;
    const int n = chain.count;
    auto node_world = [&](int k) -> glm::mat4 {
      if (k == n - 1 && chain.virtual_end) {
        for (const auto& c : plan.controls)
          if (c.joint == nodes[k]) return tw[c.limb] * c.rest_relative;
      }
      return tw[nodes[k]];
    };
    const glm::vec3 rt = pos(tw[nodes[0]]);
    const glm::vec3 ts = pos(sw[chain.source_end]), rs = pos(sw[chain.source_root]);
    const float k = 1.0f + cs.d * (chain.length_ratio - 1.0f);
    const Anchor anchor = cs.anchor == Anchor::kAuto ? Anchor::kRelative : cs.anchor;
    glm::vec3 goal;
    if (anchor == Anchor::kWorld) {
      // The source's end position carried into the target's world (same canonical point), then
      // scaled about this frame's chain root.
      const glm::vec3 world_goal = plan.target_origin + (M * (ts - plan.source_origin)) * plan.height_ratio;
      goal = rt + (world_goal - rt) * k;
    } else {
      goal = rt + (M * (ts - rs)) * (plan.height_ratio * k);
      if (anchor == Anchor::kFloor) {
        const float source_above = glm::dot(ts, plan.source_up) - plan.source_floor - chain.source_end_rest_height;
        const float above = chain.target_end_rest_height + source_above * plan.pelvis_ratio * settings.root.vertical_scale;
        goal += plan.target_up * (plan.target_floor + above - glm::dot(goal, plan.target_up));
      }
    }
    for (int q = 0; q < n; ++q) sc.points[q] = pos(node_world(q));
    for (int q = 0; q + 1 < n; ++q) sc.lengths[q] = glm::length(sc.points[q + 1] - sc.points[q]);
    IkParams params;
    params.iterations = cs.iterations;
    params.tolerance = cs.tolerance;
    solve_ik(cs.solver, {sc.points.data(), static_cast<size_t>(n)}, {sc.lengths.data(), static_cast<size_t>(n - 1)}, goal, params);
    // Positions back to rotations: a minimal swing per joint keeps its twist.
    for (int q = 0; q + 1 < n; ++q) {
      const int j = nodes[q];
      if (chain.virtual_end && q == n - 1) break;
      const glm::vec3 current = pos(node_world(q + 1)) - pos(tw[j]);
      const glm::vec3 wanted = sc.points[q + 1] - sc.points[q];
      if (glm::length(current) < 1e-12f || glm::length(wanted) < 1e-12f) continue;
      const glm::quat swing = shortest_arc(current, wanted);
      const glm::mat4& pw = parent_world(plan, tw, j);
      out[j].rotation = glm::normalize(glm::inverse(rot(pw)) * swing * rot(tw[j]));
      tw[j] = pw * out[j].matrix();
      refresh_below(plan, out, tw, j);
    }
  }
  // Control joints follow their limbs rigidly.
  follow_controls();
}

DenseClip retarget_clip(const RetargetPlan& plan, const RetargetSettings& settings, const DenseClip& source, int threads) {
  DenseClip out;
  out.frames = source.frames;
  out.joints = plan.target_joints;
  out.times = source.times;
  out.local.resize(static_cast<size_t>(out.frames) * out.joints);
  out.ancestor_world.assign(out.frames, plan.target_ancestor[0]);
  int workers = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::max(1, std::min(workers, out.frames / 16 + 1));
  auto run = [&](int w) {
    FrameScratch scratch;
    scratch.reserve(plan);
    for (int f = w; f < out.frames; f += workers)
      retarget_frame(plan, settings, source.frame(f), source.ancestor_world[f],
                     {out.local.data() + static_cast<size_t>(f) * out.joints, static_cast<size_t>(out.joints)}, scratch);
  };
  if (workers == 1) {
    run(0);
  } else {
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) pool.emplace_back(run, w);
    for (auto& t : pool) t.join();
  }
  return out;
}

}  // namespace chainshift
