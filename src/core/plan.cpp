// Compiling a RetargetPlan: joint indexing, drivers, chords, rest alignment, root motion and IK
// tables (docs/method.md §4-§5).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <glm/gtc/quaternion.hpp>

#include "chainshift/error.h"
#include "chainshift/retarget.h"

namespace chainshift {

namespace {

glm::vec3 world_pos(const Skeleton& s, int j) { return glm::vec3(s.bind_world[j][3]); }
glm::vec3 canon(const Rig& r, int j) { return r.frame.point(world_pos(*r.skeleton, j)); }

glm::quat rotation_of(const glm::mat4& m) {
  glm::mat3 r(m);
  for (int c = 0; c < 3; ++c) {
    const float l = glm::length(r[c]);
    if (l > 0.0f) r[c] /= l;
  }
  return glm::normalize(glm::quat_cast(r));
}

bool skipped(const Rig& r, int j) {
  return r.skeleton->end_site[j] || r.armature.control_bone[j] || r.armature.control_attach[j] >= 0;
}

std::vector<int> effective_children(const Rig& r, int j) {
  std::vector<int> out;
  for (int c : r.skeleton->children(j))
    if (!skipped(r, c)) out.push_back(c);
  return out;
}

// A chain's tip (the mean of its last joint's children) is part of its polyline only when it lies
// at least this fraction of the chain's reach (branch point to last joint) from the last joint. The
// study in the README: 0.4-0.5 keep every pair, 0.3 and below lose the modular man's forearms, 0.7
// and above the mech's (George) arms.
constexpr float kTipAsLimbRatio = 0.5f;

// Runs of consecutive chain nodes within 1 % of height of each other.
std::vector<std::vector<int>> collapse(const Rig& r, const Chain& c) {
  std::vector<std::vector<int>> groups;
  glm::vec3 last(0.0f);
  for (int j : c.nodes()) {
    const glm::vec3 p = canon(r, j);
    if (!groups.empty() && glm::length(p - last) < 0.01f && j != c.virtual_end) groups.back().push_back(j);
    else groups.push_back({j});
    last = p;
  }
  return groups;
}

struct ChainGeometry {
  std::vector<std::vector<int>> nodes;
  std::vector<float> x;  // arc length of each node's outgoing-bone midpoint, canonical units
  float total = 0.0f;    // polyline length
  int ankle = -1;        // leg: the ankle node (joint pairing's anchor)
  float ankle_arc = 0.0f;
  // A leg in the wider sense (kLegFootFraction): the node where it meets the ground, for foot
  // contact, contacts, planting and IK auto; the ankle when there is one. -1: not a leg.
  int foot = -1;
  int knee = -1;         // leg: the knee node (before the ankle), or -1
  float knee_arc = 0.0f;
  // Leg with a knee: the arc of the hip, the last node before the knee that has not yet descended
  // (a fifth of the knee's drop); beyond the first joint when the leg starts with a level bone.
  float hip_arc = 0.0f;
  // A leg in the wider sense (foot >= 0) whose knee is found the same way (the first node before the
  // foot below the first joint by a fifth of the descent): its hip's arc, as hip_arc; -1 if none.
  float wide_hip_arc = -1.0f;
  // Limb: the arc positions of the ends of its two main bones (shoulder, elbow, wrist), when two
  // adjacent bones carry most of its reach; empty otherwise.
  std::vector<float> limb_arc;
  float descent = 0.0f;  // how far the chain descends below its first joint, heights
};

// A leg (for standing, contacts and planting) ends in the lowest part of its own descent: its lowest
// point is nearer the floor than this fraction of how far it descends. A human ankle stands at 0.05
// of height after a 0.45 descent, the Fox's front paw at 0.11 after 0.70, the Quaternius animals' IK
// paws at 0.08-0.10 (their toes are control tails). Joint pairing keeps its stricter leg (lowest point
// under 0.05 of height): anchoring the animals' legs at knee and ankle paired the Fox's elbow with
// the Wolf's (Fox Run -> Wolf 3.3 -> 12.6 deg mean).
constexpr float kLegFootFraction = 0.25f;
// A bone below the foot candidate that drops more than this times its horizontal run is still leg.
constexpr float kSteepBone = 1.0f;
// A pelvis this far above its spine chain's first joint (heights) is a control over the back.
constexpr float kFloatingPelvis = 0.1f;
// ... and drops at least this much (heights): a toe joint straight under a human ankle (CesiumMan's,
// 0.05 of height) or a chibi's (KayKit, 0.12) is no metatarsus.
constexpr float kMetatarsusDrop = 0.15f;
// Joint pairing's leg: its lowest point under 0.05 of height, or under this fraction of its descent
// (a leg 15 % longer than rigify_human's stands its ankle at 0.0505 of its height; the animals'
// paws, at 0.15 of their legs' descent, stay out).
constexpr float kPairingFootFraction = 0.1f;
// Hip roll: a target whose hips are as wide for its legs as the source's, within this factor, keeps
// the source's sideways tilt (RetargetPlan::pelvis_roll_scale).
constexpr float kHipRollKeep = 0.8f;
constexpr float kTrailing = 0.5f;

// docs/method.md §4 item 3: the polyline (branch point, chain joints, tip), bone midpoints, and the ankle.
ChainGeometry chain_geometry(const Rig& r, const Chain& c) {
  ChainGeometry g;
  g.nodes = collapse(r, c);
  std::vector<glm::vec3> poly;
  std::vector<int> joint_at;  // polyline point -> joint (-1 for branch point / tip)
  const int parent = r.armature.parent_of(*r.skeleton, c.joints[0]);  // an attached limb: where it hangs
  if (parent >= 0) poly.push_back(canon(r, parent)), joint_at.push_back(-1);
  for (int j : c.nodes()) poly.push_back(canon(r, j)), joint_at.push_back(j);
  if (c.virtual_end < 0) {
    const auto kids = effective_children(r, c.joints.back());
    if (!kids.empty()) {
      glm::vec3 tip(0.0f);
      for (int k : kids) tip += canon(r, k);
      tip /= static_cast<float>(kids.size());
      // The tip counts when it is far from the last joint, as a wrist is from an elbow (a chain
      // that ends at the elbow, its palms separate chains: RobotExpressive, George). Finger roots a
      // palm's length from the wrist (Quaternius modular man: 0.09 of height) are no part of the
      // limb: counted, they push the forearm onto the source's upper arm.
      float reach = 0.0f;
      for (size_t k = 1; k < poly.size(); ++k) reach += glm::length(poly[k] - poly[k - 1]);
      if (glm::length(tip - poly.back()) >= kTipAsLimbRatio * reach) {
        poly.push_back(tip);
        joint_at.push_back(-1);
      }
    }
  }
  std::vector<float> a(poly.size(), 0.0f);
  for (size_t k = 1; k < poly.size(); ++k) a[k] = a[k - 1] + glm::length(poly[k] - poly[k - 1]);
  g.total = a.back();
  auto index_of = [&](int joint) {
    return static_cast<size_t>(std::find(joint_at.begin(), joint_at.end(), joint) - joint_at.begin());
  };
  g.x.resize(g.nodes.size());
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    const size_t ir = index_of(g.nodes[i].back());
    g.x[i] = ir + 1 < poly.size() ? 0.5f * (a[ir] + a[ir + 1]) : a[ir];
  }
  const size_t first = parent >= 0 ? 1 : 0;
  // Limb: the pair of adjacent bones (the branch segment excluded) with the largest total length,
  // the most distal of those within 5 % of it (a mocap clavicle is as long as a forearm: CMU), when
  // that pair spans at least half of the reach from the first joint.
  if (g.total - a[first] > 1e-9f && poly.size() >= first + 3) {
    float best = 0.0f;
    for (size_t k = first; k + 2 < poly.size(); ++k) best = std::max(best, a[k + 2] - a[k]);
    size_t pick = first;
    for (size_t k = first; k + 2 < poly.size(); ++k)
      if (a[k + 2] - a[k] >= 0.95f * best) pick = k;
    if (a[pick + 2] - a[pick] >= 0.5f * (g.total - a[first])) g.limb_arc = {a[pick], a[pick + 1], a[pick + 2]};
  }
  // Leg: lowest point (from the first chain joint on) near the ground and well below that joint.
  float lowest = std::numeric_limits<float>::max();
  for (size_t k = first; k < poly.size(); ++k) lowest = std::min(lowest, poly[k].y);
  const float descent = poly[first].y - lowest;
  g.descent = descent;
  auto lowest_third = [&] {
    for (size_t i = 0; i < g.nodes.size(); ++i)
      if (canon(r, g.nodes[i].back()).y - lowest < descent / 3.0f) return static_cast<int>(i);
    return -1;
  };
  if (descent >= 0.30f && lowest < kLegFootFraction * descent) {
    g.foot = lowest_third();
    // A digitigrade leg's hock can fall in the lowest third (the Fox's, at 0.25 of height over a 0.8
    // descent): the foot is past it while the bone below still descends more steeply than it runs
    // by at least kMetatarsusDrop (a metatarsus; a foot slopes from the ankle to the toes at well
    // under 45 degrees, or has its toe joint just under the ankle).
    while (g.foot >= 0 && static_cast<size_t>(g.foot) + 1 < g.nodes.size()) {
      const glm::vec3 a0 = canon(r, g.nodes[static_cast<size_t>(g.foot)].back());
      const glm::vec3 a1 = canon(r, g.nodes[static_cast<size_t>(g.foot) + 1].back());
      const float drop = a0.y - a1.y, run = glm::length(glm::vec2(a1.x - a0.x, a1.z - a0.z));
      if (drop <= kSteepBone * run || drop < kMetatarsusDrop) break;
      ++g.foot;
    }
  }
  // Knee: the first node before `end` below the chain's first joint by at least a fifth of the
  // descent (a reverse-jointed or digitigrade leg has a hock after it: George, the animals), or -1.
  auto drop_of = [&](int i) { return poly[first].y - canon(r, g.nodes[static_cast<size_t>(i)].back()).y; };
  auto knee_before = [&](int end) {
    for (int i = 0; i < end; ++i)
      if (drop_of(i) >= 0.2f * descent) return i;
    return -1;
  };
  // Hip: the arc of the last node before the knee that has not yet dropped a fifth of the knee's
  // drop, or `none`.
  auto hip_arc_before = [&](int knee, float none) {
    float arc = none;
    for (int i = 0; i < knee; ++i)
      if (drop_of(i) < 0.2f * drop_of(knee)) arc = a[index_of(g.nodes[static_cast<size_t>(i)].back())];
    return arc;
  };
  if (g.foot >= 0)
    if (const int knee = knee_before(g.foot); knee >= 0) g.wide_hip_arc = hip_arc_before(knee, -1.0f);
  if (lowest < std::max(0.05f, kPairingFootFraction * descent) && descent >= 0.30f) {
    g.ankle = lowest_third();
    if (g.ankle >= 0) g.ankle_arc = a[index_of(g.nodes[static_cast<size_t>(g.ankle)].back())];
    g.knee = knee_before(g.ankle);
    if (g.knee >= 0) {
      g.knee_arc = a[index_of(g.nodes[static_cast<size_t>(g.knee)].back())];
      g.hip_arc = hip_arc_before(g.knee, 0.0f);
    }
  }
  return g;
}

// Piecewise-linear node coordinates: the arc from stops[k] to stops[k + 1] maps onto [k, k + 1].
std::vector<float> piecewise(const ChainGeometry& g, const std::vector<float>& stops) {
  std::vector<float> x(g.x.size());
  const int last = static_cast<int>(stops.size()) - 2;
  for (size_t i = 0; i < x.size(); ++i) {
    int seg = 0;
    while (seg < last && g.x[i] > stops[seg + 1]) ++seg;
    const float span = stops[seg + 1] - stops[seg];
    x[i] = static_cast<float>(seg) + (span > 1e-9f ? std::clamp((g.x[i] - stops[seg]) / span, 0.0f, 1.0f) : 1.0f);
  }
  return x;
}

// Node coordinates on [0, 2] (legs: branch point -> ankle on [0, 1], ankle -> end on [1, 2]) or [0, 1].
std::vector<float> normalised(const ChainGeometry& g, bool anchored) {
  std::vector<float> x(g.x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    if (!anchored) {
      x[i] = g.total > 1e-9f ? g.x[i] / g.total : 0.0f;
    } else if (g.x[i] <= g.ankle_arc && g.ankle_arc > 1e-9f) {
      x[i] = g.x[i] / g.ankle_arc;
    } else {
      x[i] = 1.0f + (g.total - g.ankle_arc > 1e-9f ? (g.x[i] - g.ankle_arc) / (g.total - g.ankle_arc) : 0.0f);
    }
  }
  return x;
}

}  // namespace

namespace {

JointPairing pair_chains(const Rig& source, const Chain& source_chain, int source_side, const Rig& target,
                         const Chain& target_chain, int target_side) {
  const ChainGeometry gs = chain_geometry(source, source_chain);
  const ChainGeometry gt = chain_geometry(target, target_chain);
  const bool legs = gs.ankle >= 0 && gt.ankle >= 0;
  // Arms (both chains off the midline, neither descending like a leg, by 40 % of height or more)
  // with main bones on both sides are anchored at them, so that an extra hand, slot or clavicle bone
  // cannot shift the elbow.
  const bool limbs = !legs && !gs.limb_arc.empty() && !gt.limb_arc.empty() && source_side != 0 && target_side != 0 &&
                     gs.descent < 0.4f && gt.descent < 0.4f;
  // Legs with a knee on both sides: branch point -> hip, hip -> knee, knee -> ankle, ankle -> end, and
  // the target knee takes the source knee (a plantigrade knee onto a reverse-jointed leg's knee, not
  // its hock). The hip stop keeps a level hip-width bone (the Trex's BackLeg) off the thigh.
  const bool knees = legs && gs.knee >= 0 && gt.knee >= 0;
  // Legs in the wider sense on both sides, not paired as legs above (an IK paw 0.08 of height up):
  // branch point -> hip, hip -> end, so that a level hip-width bone (the Apatosaurus's BackLeg) is
  // not paired with a thigh (the Horse's) on the one side and its hip joint with the knee.
  const bool hips = !legs && !limbs && gs.wide_hip_arc > 0.0f && gt.wide_hip_arc > 0.0f && source_side != 0 && target_side != 0;
  auto coordinates = [&](const ChainGeometry& g) {
    // Arms: branch point -> shoulder, shoulder -> elbow, elbow -> wrist, wrist -> end.
    if (limbs) return piecewise(g, {0.0f, g.limb_arc[0], g.limb_arc[1], g.limb_arc[2], g.total});
    if (knees) return piecewise(g, {0.0f, g.hip_arc, g.knee_arc, g.ankle_arc, g.total});
    if (hips) return piecewise(g, {0.0f, g.wide_hip_arc, g.total});
    return normalised(g, legs);
  };
  const std::vector<float> xs = coordinates(gs), xt = coordinates(gt);
  JointPairing p;
  p.target_nodes = gt.nodes;
  p.source_nodes = gs.nodes;
  if (legs) p.target_ankle = gt.ankle, p.source_ankle = gs.ankle;
  const size_t T = gt.nodes.size(), S = gs.nodes.size();
  const double kInf = std::numeric_limits<double>::infinity();
  auto cost = [&](size_t i, size_t k) -> double {
    if (legs && static_cast<int>(i) == gt.ankle && static_cast<int>(k) != gs.ankle) return kInf;
    if (knees && static_cast<int>(i) == gt.knee && static_cast<int>(k) != gs.knee) return kInf;
    return std::abs(xt[i] - xs[k]);
  };
  // Order-preserving DP: D[i][k] = cost(i,k) + min_{k' <= k} D[i-1][k'].
  std::vector<double> D(T * S, kInf);
  for (size_t k = 0; k < S; ++k) D[k] = cost(0, k);
  for (size_t i = 1; i < T; ++i) {
    double best = kInf;
    for (size_t k = 0; k < S; ++k) {
      best = std::min(best, D[(i - 1) * S + k]);
      D[i * S + k] = cost(i, k) + best;
    }
  }
  p.target_x = xt;
  p.source_x = xs;
  p.anchored = legs || limbs || hips;
  auto trails = [](const Rig& r, const ChainGeometry& g) {
    if (g.nodes.size() < 2) return false;
    const glm::vec3 chord = r.frame.direction(world_pos(*r.skeleton, g.nodes.back().back()) - world_pos(*r.skeleton, g.nodes.front().back()));
    return chord.z < -kTrailing * glm::length(chord);
  };
  p.trailing = trails(source, gs) && trails(target, gt);
  p.source_node.assign(T, 0);
  size_t limit = S;
  for (size_t i = T; i-- > 0;) {
    size_t pick = 0;
    double best = kInf;
    for (size_t k = 0; k < limit; ++k)
      if (D[i * S + k] < best) best = D[i * S + k], pick = k;  // strict: ties keep the lowest index
    p.source_node[i] = static_cast<int>(pick);
    limit = pick + 1;
  }
  // An arm's nodes before its shoulder (a clavicle) have nothing to imitate when the source's arm
  // starts at its shoulder (KayKit's): driven by the upper arm, the clavicle would lift the shoulder
  // with every swing of the arm (KayKit Walking_A onto rigify_human: shoulder line 22 deg off).
  p.driven.assign(T, 1);
  if (limbs)
    for (size_t i = 0; i < T; ++i)
      if (xt[i] < 1.0f && xs[static_cast<size_t>(p.source_node[i])] >= 1.0f) p.driven[i] = 0;
  return p;
}

}  // namespace

JointPairing pair_joints(const Rig& source, int source_chain, const Rig& target, int target_chain) {
  return pair_chains(source, source.armature.chains[source_chain], chain_side(source, source_chain), target,
                     target.armature.chains[target_chain], chain_side(target, target_chain));
}

std::vector<int> bridged_chains(const Rig& source, const Rig& target, const ChainMapping& mapping, int target_chain) {
  std::vector<int> path;
  if (target_chain <= 0 || static_cast<size_t>(target_chain) >= mapping.pairs.size()) return path;
  const int s = mapping.pairs[static_cast<size_t>(target_chain)].source_chain;
  if (s <= 0) return path;
  const Armature& ta = target.armature;
  const int side = chain_side(target, target_chain);
  int c = target_chain;
  for (int u = ta.chains[c].parent_chain; u > 0; c = u, u = ta.chains[u].parent_chain) {
    if (mapping.pairs[static_cast<size_t>(u)].source_chain >= 0) break;
    // Only a chain that continues straight into the next one (split there by a branch) and lies on
    // the same side.
    if (ta.parent_of(*target.skeleton, ta.chains[c].joints.front()) != ta.chains[u].joints.back() ||
        ta.chains[u].virtual_end >= 0 || chain_side(target, u) != side)
      return {};
    path.insert(path.begin(), u);
  }
  if (path.empty()) return path;
  const int above = ta.chains[path.front()].parent_chain;
  if (above < 0 || mapping.pairs[static_cast<size_t>(above)].source_chain != source.armature.chains[s].parent_chain) return {};
  return path;
}

namespace {

// Rest bone direction of a joint (world): to the next node of its chain; at the chain's end, to
// whichever of the mean of its children or one child bone is closest to `prefer_canonical` (a
// direction in the canonical frame, so rigs in different axes compare); for a leaf or a zero-length
// bone, along the incoming bone.
glm::vec3 rest_direction(const Rig& r, const std::vector<std::vector<int>>& nodes, size_t node, int joint,
                         const glm::vec3* prefer_canonical) {
  const Skeleton& s = *r.skeleton;
  const glm::vec3 pj = world_pos(s, joint);
  const float eps = 1e-6f * r.frame.height;
  if (node + 1 < nodes.size()) {
    const glm::vec3 d = world_pos(s, nodes[node + 1].back()) - pj;
    if (glm::length(d) > eps) return d;
  } else {
    std::vector<glm::vec3> options;
    const auto kids = effective_children(r, joint);
    if (!kids.empty()) {
      glm::vec3 mean(0.0f);
      for (int k : kids) mean += world_pos(s, k);
      options.push_back(mean / static_cast<float>(kids.size()) - pj);
      if (kids.size() > 1)
        for (int k : kids) options.push_back(world_pos(s, k) - pj);
    }
    glm::vec3 best(0.0f);
    float best_cos = -2.0f;
    for (const glm::vec3& o : options) {
      if (glm::length(o) <= eps) continue;
      const float c = prefer_canonical && glm::length(*prefer_canonical) > 0.0f
                          ? glm::dot(glm::normalize(r.frame.direction(o)), glm::normalize(*prefer_canonical))
                          : 0.0f;
      if (c > best_cos) best_cos = c, best = o;
    }
    if (best_cos > -2.0f) return best;
  }
  for (int p = s.parents[joint]; p >= 0; p = s.parents[p]) {
    const glm::vec3 d = pj - world_pos(s, p);
    if (glm::length(d) > eps) return d;
  }
  return glm::vec3(0.0f);
}

float lowest_rest(const Skeleton& s, const glm::vec3& up) {
  float lo = std::numeric_limits<float>::max();
  for (int j = 0; j < s.joint_count(); ++j)
    if (!s.end_site[j]) lo = std::min(lo, glm::dot(world_pos(s, j), up));
  return lo;
}

}  // namespace

float clip_floor(const Skeleton& s, const Clip& clip, const glm::vec3& up) {
  const DenseClip d = sample_dense(s, clip);
  const std::vector<glm::mat4> w = world_transforms(s, d);
  std::vector<float> lows(d.frames, std::numeric_limits<float>::max());
  for (int f = 0; f < d.frames; ++f)
    for (int j = 0; j < d.joints; ++j)
      if (!s.end_site[j]) lows[f] = std::min(lows[f], glm::dot(glm::vec3(w[static_cast<size_t>(f) * d.joints + j][3]), up));
  if (lows.empty()) return 0.0f;
  const size_t k = static_cast<size_t>(0.05 * static_cast<double>(lows.size() - 1));
  std::nth_element(lows.begin(), lows.begin() + k, lows.end());
  return lows[k];
}

namespace {

// Preorder numbers, preorder extents and the largest joint index of every subtree (iterative DFS:
// no recursion depth limit).
void fill_subtrees(RetargetPlan& plan) {
  const std::vector<int>& parents = plan.target_parents;
  const int n = static_cast<int>(parents.size());
  std::vector<std::vector<int>> children(n);
  std::vector<int> roots;
  for (int j = 0; j < n; ++j) (parents[j] >= 0 ? children[parents[j]] : roots).push_back(j);
  plan.target_preorder.assign(n, 0);
  plan.target_preorder_end.assign(n, 0);
  plan.target_subtree_last.assign(n, 0);
  int counter = 0;
  std::vector<std::pair<int, size_t>> stack;
  for (int r : roots) {
    stack.push_back({r, 0});
    plan.target_preorder[r] = counter++;
    while (!stack.empty()) {
      auto& [j, next] = stack.back();
      if (next < children[j].size()) {
        const int c = children[j][next++];
        plan.target_preorder[c] = counter++;
        stack.push_back({c, 0});
      } else {
        const int done = j;
        plan.target_preorder_end[done] = counter - 1;
        int last = done;
        for (int c : children[done]) last = std::max(last, plan.target_subtree_last[c]);
        plan.target_subtree_last[done] = last;
        stack.pop_back();
      }
    }
  }
  // Depth first: every joint's preorder number is its index (each subtree is [j, last]).
  plan.target_depth_first = true;
  for (int j = 0; j < n; ++j)
    if (plan.target_preorder[j] != j) plan.target_depth_first = false;
}

RetargetPlan compile(const Rig& source, const Rig& target, const ChainMapping& mapping, const RetargetSettings& settings,
                     const Clip* source_clip) {
  const Skeleton& ss = *source.skeleton;
  const Skeleton& ts = *target.skeleton;
  RetargetPlan plan;
  plan.source_joints = ss.joint_count();
  plan.target_joints = ts.joint_count();
  plan.source_parents = ss.parents;
  plan.target_parents = ts.parents;
  plan.target_rest_local = ts.rest_local;
  plan.target_ancestor = {ts.ancestor_world};
  const int nt = ts.joint_count();
  plan.driver.assign(nt, -1);
  plan.chord_to.assign(nt, -1);
  plan.chord_rest.assign(nt, glm::vec3(0.0f));
  plan.chord_from_next.assign(nt, -1);
  plan.chord_to_next.assign(nt, -1);
  plan.chord_from_t.assign(nt, 0.0f);
  plan.chord_to_t.assign(nt, 0.0f);
  plan.post.assign(nt, glm::quat(1, 0, 0, 0));
  plan.source_bind_inverse.resize(ss.joint_count());
  for (int j = 0; j < ss.joint_count(); ++j) plan.source_bind_inverse[j] = glm::inverse(rotation_of(ss.bind_world[j]));
  const glm::mat3 rs = source.frame.rotation, rt = target.frame.rotation;
  const glm::quat Rs = glm::quat_cast(rs), Rt = glm::quat_cast(rt);
  plan.source_to_target = glm::normalize(glm::inverse(Rt) * Rs);
  const glm::quat M = plan.source_to_target, Minv = glm::inverse(M);
  plan.height_ratio = target.frame.height / source.frame.height;
  plan.source_origin = source.frame.origin;
  plan.target_origin = target.frame.origin;
  if (mapping.pairs.size() != target.armature.chains.size())
    throw Error("mapping has " + std::to_string(mapping.pairs.size()) + " pairs for " +
                std::to_string(target.armature.chains.size()) + " target chains", ErrorCode::kInvalidArgument);

  auto align = [&](const glm::vec3& target_dir_world, const glm::vec3& source_dir_world) {
    if (settings.alignment == RestAlignment::kNone) return glm::quat(1, 0, 0, 0);
    const glm::quat a = shortest_arc(target.frame.direction(target_dir_world), source.frame.direction(source_dir_world));
    return glm::normalize(glm::inverse(Rt) * a * Rt);  // canonical -> target world
  };

  // The pelvis: driven by the source pelvis, A = I.
  plan.source_pelvis = source.armature.pelvis;
  plan.target_pelvis = target.armature.pelvis;
  plan.driver[plan.target_pelvis] = plan.source_pelvis;
  plan.post[plan.target_pelvis] = glm::normalize(Minv * rotation_of(ts.bind_world[plan.target_pelvis]));
  // Rest alignment of the pelvis, about the left axis only: the pelvis-to-spine-end line of the
  // target at rest pitches like the source's (a fox's low hip joint, a mech's tilted body). Turning
  // it about up or forward would turn the hip line too. The spine: the matched midline child chain
  // of the root chain that reaches furthest up and forward.
  if (settings.alignment != RestAlignment::kNone) {
    int spine = -1;
    float best = -std::numeric_limits<float>::max();
    const glm::vec3 tp = world_pos(ts, plan.target_pelvis);
    for (size_t k = 0; k < mapping.pairs.size(); ++k) {
      const ChainPair& pair = mapping.pairs[k];
      if (pair.source_chain <= 0 || pair.target_chain <= 0) continue;
      const std::vector<int> bridge = bridged_chains(source, target, mapping, pair.target_chain);
      const int parent = bridge.empty() ? target.armature.chains[pair.target_chain].parent_chain
                                        : target.armature.chains[bridge.front()].parent_chain;
      if (parent != 0 || source.armature.chains[pair.source_chain].parent_chain != 0) continue;
      if (chain_side(target, pair.target_chain) != 0) continue;
      const glm::vec3 c = target.frame.point(world_pos(ts, target.armature.chains[pair.target_chain].joints.back())) - target.frame.point(tp);
      if (c.y + c.z > best) best = c.y + c.z, spine = static_cast<int>(k);
    }
    if (spine >= 0) {
      const ChainPair& pair = mapping.pairs[spine];
      glm::vec3 t = target.frame.direction(world_pos(ts, target.armature.chains[pair.target_chain].joints.back()) - tp);
      // A source pelvis that is a control floating above the back (the Quaternius dinosaurs' Body,
      // 0.3-0.45 of height above their hips) says nothing about the spine's pitch: the line starts at
      // the spine chain's first joint instead (Apatosaurus -> Horse spine 16.5 -> 13.6 deg).
      const Chain& sc = source.armature.chains[pair.source_chain];
      glm::vec3 from = world_pos(ss, plan.source_pelvis);
      if (source.frame.point(from).y - source.frame.point(world_pos(ss, sc.joints.front())).y > kFloatingPelvis)
        from = world_pos(ss, sc.joints.front());
      glm::vec3 s = source.frame.direction(world_pos(ss, sc.joints.back()) - from);
      t.x = s.x = 0.0f;  // canonical x is left: in the sagittal plane
      if (glm::length(t) > 0.0f && glm::length(s) > 0.0f) {
        const glm::quat a = shortest_arc(glm::normalize(t), glm::normalize(s));
        plan.post[plan.target_pelvis] =
            glm::normalize(Minv * glm::normalize(glm::inverse(Rt) * a * Rt) * rotation_of(ts.bind_world[plan.target_pelvis]));
      }
    }
  }

  for (const ChainPair& pair : mapping.pairs) {
    if (pair.source_chain < 0 || pair.target_chain == 0) continue;
    // A target chain bridged to its unmatched parent chains (bridged_chains) pairs as one chain with them.
    Chain bridged = target.armature.chains[pair.target_chain];
    const std::vector<int> bridge = bridged_chains(source, target, mapping, pair.target_chain);
    if (!bridge.empty()) {
      std::vector<int> joints;
      for (int u : bridge) joints.insert(joints.end(), target.armature.chains[u].joints.begin(), target.armature.chains[u].joints.end());
      bridged.joints.insert(bridged.joints.begin(), joints.begin(), joints.end());
      bridged.parent_chain = target.armature.chains[bridge.front()].parent_chain;
    }
    const Chain& tc = bridged;
    const Chain& sc = source.armature.chains[pair.source_chain];
    const JointPairing jp = pair_chains(source, sc, chain_side(source, pair.source_chain), target, tc,
                                        chain_side(target, pair.target_chain));
    const size_t T = jp.target_nodes.size();
    // The source's polyline at target node i's coordinate, as a point between the joint of source
    // node `base` and a neighbouring node's joint: (neighbour joint or -1, fraction).
    auto resampled = [&](size_t i, size_t base) -> std::pair<int, float> {
      if (jp.anchored) return {-1, 0.0f};
      // Coordinates from each chain's first node to its last (the bone from the branch point into
      // the chain is not part of the shape the chords resample).
      auto from_first = [&](const std::vector<float>& v, size_t k) {
        if (!jp.trailing) return v[k];
        const float span = v.back() - v.front();
        return span > 1e-6f ? (v[k] - v.front()) / span : 0.0f;
      };
      std::vector<float> xs(jp.source_x.size());
      for (size_t k = 0; k < xs.size(); ++k) xs[k] = from_first(jp.source_x, k);
      const float x = from_first(jp.target_x, i), xb = xs[base];
      if (x > xb && base + 1 < xs.size() && xs[base + 1] > xb && x < xs[base + 1] + 1e-6f)
        return {jp.source_nodes[base + 1].back(), std::min(1.0f, (x - xb) / (xs[base + 1] - xb))};
      if (x < xb && base > 0 && xs[base - 1] < xb && x > xs[base - 1] - 1e-6f)
        return {jp.source_nodes[base - 1].back(), std::min(1.0f, (xb - x) / (xb - xs[base - 1]))};
      return {-1, 0.0f};
    };
    for (size_t i = 0; i < T; ++i) {
      if (!jp.driven[i]) continue;
      const auto& src_node = jp.source_nodes[jp.source_node[i]];
      const int d = src_node.back();
      int chord = -1;
      std::pair<int, float> from{-1, 0.0f}, to{-1, 0.0f};
      if (i + 1 < T) {
        from = resampled(i, static_cast<size_t>(jp.source_node[i]));
        to = resampled(i + 1, static_cast<size_t>(jp.source_node[i + 1]));
        if (jp.source_node[i + 1] != jp.source_node[i] || from.first >= 0 || to.first >= 0)
          chord = jp.source_nodes[jp.source_node[i + 1]].back();
      }
      auto at = [&](int joint, const std::pair<int, float>& p) {
        const glm::vec3 a = world_pos(ss, joint);
        return p.first >= 0 ? a + p.second * (world_pos(ss, p.first) - a) : a;
      };
      glm::vec3 source_dir;
      if (chord >= 0) {
        source_dir = at(chord, to) - at(d, from);
      } else {
        const size_t sn = static_cast<size_t>(jp.source_node[i]);
        source_dir = rest_direction(source, jp.source_nodes, sn, d, nullptr);
      }
      for (int j : jp.target_nodes[i]) {
        if (j == tc.virtual_end) continue;  // follows its limb, never driven on its own
        plan.driver[j] = d;
        if (chord >= 0 && glm::length(source_dir) > 1e-6f * source.frame.height) {
          plan.chord_to[j] = chord;
          plan.chord_rest[j] = source_dir;
          plan.chord_from_next[j] = from.first, plan.chord_from_t[j] = from.second;
          plan.chord_to_next[j] = to.first, plan.chord_to_t[j] = to.second;
        }
        const glm::vec3 source_dir_canonical = source.frame.direction(source_dir);
        const glm::vec3 target_dir = rest_direction(target, jp.target_nodes, i, j, &source_dir_canonical);
        const glm::quat A = glm::length(target_dir) > 0.0f && glm::length(source_dir) > 0.0f ? align(target_dir, source_dir)
                                                                                              : glm::quat(1, 0, 0, 0);
        plan.post[j] = glm::normalize(Minv * A * rotation_of(ts.bind_world[j]));
      }
    }
    const ChainGeometry tg = chain_geometry(target, tc);
    // IK chain. A leg paired by its ankle solves for the ankle (the feet and toes below it keep their
    // imitated rotations): a chibi's large foot must not bend a human's knee to reach its toe.
    std::vector<int> nodes = tc.nodes();
    size_t last_target_node = jp.target_nodes.size() - 1;
    if (jp.target_ankle >= 0) {
      last_target_node = static_cast<size_t>(jp.target_ankle);
      const int ankle_joint = jp.target_nodes[last_target_node].back();
      nodes.erase(std::find(nodes.begin(), nodes.end(), ankle_joint) + 1, nodes.end());
    }
    float target_length = 0.0f;
    for (size_t q = 0; q + 1 < nodes.size(); ++q) target_length += glm::length(world_pos(ts, nodes[q + 1]) - world_pos(ts, nodes[q]));
    if (nodes.size() >= 2 && target_length > 0.0f) {
      RetargetPlan::IkChain ik;
      ik.name = tc.name;
      ik.first = static_cast<int>(plan.ik_joints.size());
      ik.count = static_cast<int>(nodes.size());
      // The goal comes from the source joints paired with the target chain's first and last nodes, so
      // a leg that ends at the ankle takes the source's ankle, not its toe.
      const std::vector<int> snodes = sc.nodes();
      ik.source_root = jp.source_nodes[jp.source_node.front()].back();
      ik.source_end = jp.source_nodes[jp.source_node[last_target_node]].back();
      float sub_length = 0.0f;
      bool inside = false;
      for (size_t q = 0; q + 1 < snodes.size(); ++q) {
        if (snodes[q] == ik.source_root) inside = true;
        if (snodes[q] == ik.source_end) break;
        if (inside) sub_length += glm::length(world_pos(ss, snodes[q + 1]) - world_pos(ss, snodes[q]));
      }
      const float rel_s = sub_length / source.frame.height, rel_t = target_length / target.frame.height;
      ik.length_ratio = rel_s > 0.0f ? rel_t / rel_s : 1.0f;
      ik.virtual_end = nodes.back() == tc.virtual_end;
      ik.leg = tg.foot >= 0;
      ik.source_end_rest_height = glm::dot(world_pos(ss, ik.source_end), source.frame.up) - lowest_rest(ss, source.frame.up);
      ik.target_end_rest_height = glm::dot(world_pos(ts, nodes.back()), target.frame.up) - lowest_rest(ts, target.frame.up);
      // The toes: the nodes after the ankles, when both legs have one and the target's is a child of
      // its ankle (not a virtual end).
      if (jp.target_ankle >= 0 && jp.source_ankle >= 0 && static_cast<size_t>(jp.target_ankle) + 1 < jp.target_nodes.size() &&
          static_cast<size_t>(jp.source_ankle) + 1 < jp.source_nodes.size()) {
        const int toe = jp.target_nodes[static_cast<size_t>(jp.target_ankle) + 1].front();
        const int source_toe = jp.source_nodes[static_cast<size_t>(jp.source_ankle) + 1].back();
        if (toe != tc.virtual_end && ts.parents[toe] == nodes.back() && !ss.end_site[source_toe]) {
          ik.target_toe = toe, ik.source_toe = source_toe;
          ik.source_toe_ground = glm::dot(world_pos(ss, source_toe), source.frame.up) - lowest_rest(ss, source.frame.up);  // a rest height until the floor is known
          ik.target_toe_rest_height = glm::dot(world_pos(ts, toe), target.frame.up) - lowest_rest(ts, target.frame.up);
        }
      }
      plan.ik_joints.insert(plan.ik_joints.end(), nodes.begin(), nodes.end());
      plan.ik_chains.push_back(ik);
    }
  }
  // Chords across chains: a driven joint without a chord whose bone leads to a chain of one joint
  // driven from further down the source (two or more source joints below its driver) follows the
  // source's chord to that joint: that bone is the only one the target has for the source chain's
  // bend. George's neck is the last joint of its torso chain (the shoulders branch from it) and its
  // one bone to the head (a chain of its own) spans CMU's Spine1, Neck and Neck1: imitating Spine1
  // alone left the neck 12 deg off. Where the child chain has bones of its own (RobotExpressive's
  // Neck-Head, rigify's spine.004-006), they carry the bend, and the chord would only turn the
  // shoulders (measured: shoulder line 0.8 -> 3.0 deg). Only where exactly one child is so driven.
  {
    std::vector<char> lone(static_cast<size_t>(nt), 0);  // first joint of a target chain of one node
    for (const Chain& c : target.armature.chains)
      if (c.nodes().size() == 1) lone[static_cast<size_t>(c.joints.front())] = 1;
    auto levels_below = [&](int ancestor, int joint) {
      int n = 0;
      for (int q = joint; q >= 0; q = ss.parents[q], ++n)
        if (q == ancestor) return n;
      return -1;
    };
    // Per target joint: its one child so driven (count 1), in one pass over the children.
    std::vector<int> child_of(static_cast<size_t>(nt), -1), count(static_cast<size_t>(nt), 0);
    for (int k = 0; k < nt; ++k) {
      const int j = ts.parents[k];
      if (j < 0 || !lone[static_cast<size_t>(k)] || plan.driver[k] < 0 || plan.driver[j] < 0) continue;
      if (levels_below(plan.driver[j], plan.driver[k]) < 2) continue;
      child_of[static_cast<size_t>(j)] = k;
      ++count[static_cast<size_t>(j)];
    }
    for (int j = 0; j < nt; ++j) {
      const int d = plan.driver[j];
      if (d < 0 || plan.chord_to[j] >= 0 || j == plan.target_pelvis || count[static_cast<size_t>(j)] != 1) continue;
      const int child = child_of[static_cast<size_t>(j)];
      const int to = plan.driver[child];
      const glm::vec3 chord = world_pos(ss, to) - world_pos(ss, d);
      const glm::vec3 bone = world_pos(ts, child) - world_pos(ts, j);
      if (glm::length(chord) <= 1e-6f * source.frame.height || glm::length(bone) <= 1e-6f * target.frame.height) continue;
      plan.chord_to[j] = to;
      plan.chord_rest[j] = chord;
      plan.post[j] = glm::normalize(Minv * align(bone, chord) * rotation_of(ts.bind_world[j]));
    }
  }
  // The feet: each character's legs' foot nodes (an ankle, or an IK paw), matched or not, each with
  // its rest height above the lowest rest joint; foot contact compares the lowest of each side's,
  // so an unmatched leg (at rest) stands too. Contacts are found for the source's feet and every
  // joint below them.
  auto feet_of = [](const Rig& r, std::vector<int>& feet, std::vector<float>* rest, std::vector<int>* below) {
    const Skeleton& s = *r.skeleton;
    const glm::vec3 up = glm::normalize(r.frame.up);
    auto add = [&](int j, std::vector<int>& out, std::vector<float>* heights) {
      if (std::find(out.begin(), out.end(), j) != out.end()) return;
      out.push_back(j);
      if (heights) heights->push_back(glm::dot(world_pos(s, j), up) - lowest_rest(s, up));
    };
    for (size_t ci = 0; ci < r.armature.chains.size(); ++ci) {
      const Chain& c = r.armature.chains[ci];
      const ChainGeometry g = chain_geometry(r, c);
      // Legs stand beside the midline (a tail that rests on the ground is no leg: the Apatosaurus's).
      if (g.foot < 0 || chain_side(r, static_cast<int>(ci)) == 0) continue;
      const int foot = g.nodes[static_cast<size_t>(g.foot)].back();
      add(foot, feet, rest);
      if (!below) continue;
      for (int j = foot; j < s.joint_count(); ++j) {
        bool inside = j == foot;
        for (int p = s.parents[j]; p >= 0 && !inside; p = s.parents[p]) inside = p == foot;
        if (inside && !s.end_site[j]) add(j, *below, nullptr);
      }
    }
  };
  feet_of(target, plan.target_feet, &plan.target_foot_rest, nullptr);
  feet_of(source, plan.source_feet, &plan.source_foot_rest, &plan.source_contact_joints);
  for (int j = 0; j < nt && static_cast<size_t>(j) < target.armature.attach_parent.size(); ++j)
    if (const int to = target.armature.attach_parent[j]; to >= 0)
      plan.attachments.push_back({j, to, glm::vec3(glm::inverse(ts.bind_world[to]) * ts.bind_world[j][3])});
  for (int j = 0; j < nt; ++j)
    if (target.armature.control_attach[j] >= 0) {
      const int limb = target.armature.control_attach[j];
      plan.controls.push_back({j, limb, glm::inverse(ts.bind_world[limb]) * ts.bind_world[j]});
    }

  // Same rig in two files: every non-End-Site joint has a namesake with the same parent and the
  // same canonical rest position (1e-3 of height).
  plan.same_rig = true;
  int real_source = 0, real_target = 0;
  for (int j = 0; j < ss.joint_count(); ++j) real_source += !ss.end_site[j];
  for (int j = 0; j < nt; ++j) {
    if (ts.end_site[j]) continue;
    ++real_target;
    const int k = ss.find(ts.names[j]);
    const int tp = ts.parents[j];
    if (k < 0 || ss.end_site[k] || (tp < 0) != (ss.parents[k] < 0) ||
        (tp >= 0 && ss.names[ss.parents[k]] != ts.names[tp]) ||
        glm::length(source.frame.point(world_pos(ss, k)) - target.frame.point(world_pos(ts, j))) > 1e-3f) {
      plan.same_rig = false;
      break;
    }
  }
  if (real_source != real_target) plan.same_rig = false;
  plan.source_rest_translation.resize(ss.joint_count());
  for (int j = 0; j < ss.joint_count(); ++j) plan.source_rest_translation[j] = ss.rest_local[j].translation;
  if (plan.same_rig) {
    // Translations travel with the rotations, so the chord swing (which stands in for them) would
    // count the same stretch twice.
    std::fill(plan.chord_to.begin(), plan.chord_to.end(), -1);
    std::fill(plan.chord_from_next.begin(), plan.chord_from_next.end(), -1);
    std::fill(plan.chord_to_next.begin(), plan.chord_to_next.end(), -1);
    plan.notes.push_back("source and target are the same rig: joint translations are transferred too");
  }

  // Root motion.
  plan.source_up = glm::normalize(source.frame.up);
  plan.target_up = glm::normalize(target.frame.up);
  plan.source_pelvis_rest = world_pos(ss, plan.source_pelvis);
  plan.target_pelvis_rest = world_pos(ts, plan.target_pelvis);
  const float s_low = lowest_rest(ss, plan.source_up), t_low = lowest_rest(ts, plan.target_up);
  const float hs = glm::dot(plan.source_pelvis_rest, plan.source_up) - s_low;
  const float ht = glm::dot(plan.target_pelvis_rest, plan.target_up) - t_low;
  plan.pelvis_ratio = (hs < 0.1f * source.frame.height || ht < 0.1f * target.frame.height || hs <= 0.0f)
                          ? target.frame.height / source.frame.height
                          : ht / hs;
  // The target stands on its world floor (up = 0, where glTF and BVH put the ground). The source's
  // floor is up = 0 too, unless its rest pose is not grounded (auto) or clip mode says so: then the
  // 5th percentile of its lowest joint over the clip. The same rig in two files shares its ground.
  const bool source_grounded = std::abs(s_low) <= 0.05f * source.frame.height;
  const bool from_clip = settings.root.floor == FloorMode::kClip || (settings.root.floor == FloorMode::kAuto && !source_grounded);
  plan.source_floor = from_clip ? (source_clip ? clip_floor(ss, *source_clip, plan.source_up) : s_low) : 0.0f;
  // The source toes' grounds (RetargetPlan::IkChain::source_toe_ground).
  {
    std::vector<int> toes;
    for (const auto& c : plan.ik_chains)
      if (c.source_toe >= 0) toes.push_back(c.source_toe);
    std::vector<float> grounds;
    if (source_clip && !toes.empty()) {
      const DenseClip d = sample_dense(ss, *source_clip);
      const std::vector<glm::mat4> w = world_transforms(ss, d);
      for (int toe : toes) {
        std::vector<float> h(static_cast<size_t>(d.frames));
        for (int f = 0; f < d.frames; ++f) h[static_cast<size_t>(f)] = glm::dot(glm::vec3(w[static_cast<size_t>(f) * d.joints + toe][3]), plan.source_up);
        if (h.empty()) break;
        const size_t k = static_cast<size_t>(0.05 * static_cast<double>(h.size() - 1));
        std::nth_element(h.begin(), h.begin() + static_cast<long>(k), h.end());
        grounds.push_back(h[k]);
      }
    }
    size_t next = 0;
    for (auto& c : plan.ik_chains) {
      if (c.source_toe < 0) continue;
      c.source_toe_ground = grounds.size() == toes.size() ? grounds[next] : plan.source_floor + c.source_toe_ground;
      ++next;
    }
  }
  plan.target_floor = 0.0f;
  if (plan.same_rig && settings.root.floor == FloorMode::kAuto && !source_grounded) plan.target_floor = plan.source_floor * plan.height_ratio;
  (void)t_low;
  if (!source_grounded && settings.root.floor == FloorMode::kAuto)
    plan.notes.push_back("source rest pose is not grounded: its floor is taken from the clip");
  const int pp = ts.parents[plan.target_pelvis];
  plan.target_pelvis_parent_rest = pp >= 0 ? ts.bind_world[pp] : ts.ancestor_world;
  // The pelvis's parent chain is at rest in every frame (only the pelvis of the root chain is
  // driven), but its rest is the node pose composed with the bind: use FK of rest locals.
  if (pp >= 0) {
    glm::mat4 w = ts.ancestor_world;
    std::vector<int> path;
    for (int p = pp; p >= 0; p = ts.parents[p]) path.push_back(p);
    for (auto it = path.rbegin(); it != path.rend(); ++it) w = w * ts.rest_local[*it].matrix();
    plan.target_pelvis_parent_rest = w;
  }

  // Hip roll (RetargetPlan::pelvis_roll_scale): a biped's two leg chains on each side; the hip line
  // between their first joints, the legs' lengths from hip to goal joint. The vertical step between
  // the hips is hip width * sin(tilt); the legs imitate the source's directions, so they take up
  // steps in proportion to their length: the target's tilt keeps step / leg length.
  {
    const RetargetPlan::IkChain* legs[2] = {nullptr, nullptr};
    int count = 0;
    for (const auto& c : plan.ik_chains)
      if (c.leg && count++ < 2) legs[count - 1] = &c;
    if (settings.root.level_hips && count == 2 && plan.target_pelvis >= 0) {
      auto target_length = [&](const RetargetPlan::IkChain& c) {
        float l = 0.0f;
        for (int q = 0; q + 1 < c.count; ++q)
          l += glm::length(world_pos(ts, plan.ik_joints[c.first + q + 1]) - world_pos(ts, plan.ik_joints[c.first + q]));
        return l;
      };
      auto source_length = [&](const RetargetPlan::IkChain& c) {
        float l = 0.0f;
        for (int j = c.source_end; j != c.source_root && j >= 0; j = ss.parents[j])
          if (ss.parents[j] >= 0) l += glm::length(world_pos(ss, j) - world_pos(ss, ss.parents[j]));
        return l;
      };
      const glm::vec3 hip_t = world_pos(ts, plan.ik_joints[legs[0]->first]) - world_pos(ts, plan.ik_joints[legs[1]->first]);
      const glm::vec3 hip_s = world_pos(ss, legs[0]->source_root) - world_pos(ss, legs[1]->source_root);
      const float lt = 0.5f * (target_length(*legs[0]) + target_length(*legs[1]));
      const float ls = 0.5f * (source_length(*legs[0]) + source_length(*legs[1]));
      const float wt = glm::length(hip_t - plan.target_up * glm::dot(hip_t, plan.target_up));
      const float ws = glm::length(hip_s - plan.source_up * glm::dot(hip_s, plan.source_up));
      if (lt > 0.0f && ls > 0.0f && wt > 1e-6f * target.frame.height && ws > 1e-6f * source.frame.height) {
        const float scale = (ws / ls) / (wt / lt);
        if (scale < kHipRollKeep) {
          plan.pelvis_roll_scale = scale;
          plan.pelvis_hip_line = glm::inverse(rotation_of(ts.bind_world[plan.target_pelvis])) * hip_t;
          char note[160];
          std::snprintf(note, sizeof note, "hips %.2fx as wide for their legs as the source's: the pelvis tilts sideways by %.2f of the source's sine",
                        1.0f / scale, scale);
          plan.notes.push_back(note);
        }
      }
    }
  }

  // Tables for the evaluation (see RetargetPlan): subtree ranges, rest matrices, the source joints
  // a frame reads and the target joints whose world rotation a driven child reads.
  fill_subtrees(plan);
  plan.target_rest_matrix.resize(nt);
  for (int j = 0; j < nt; ++j) plan.target_rest_matrix[j] = plan.target_rest_local[j].matrix();
  {
    const int ns = plan.source_joints;
    std::vector<std::uint8_t> needed(ns, 0), driver(ns, 0);
    auto need = [&](int j) {
      if (j >= 0 && j < ns) needed[j] = 1;
    };
    for (int j = 0; j < nt; ++j) {
      const int d = plan.driver[j];
      if (d < 0) continue;
      need(d);
      driver[d] = 1;
      need(plan.chord_to[j]);
      need(plan.chord_from_next[j]);
      need(plan.chord_to_next[j]);
      if (plan.same_rig) need(plan.source_parents[d]);
    }
    need(plan.source_pelvis);
    for (int j : plan.source_feet) need(j);
    for (const auto& c : plan.ik_chains) {
      need(c.source_root), need(c.source_end);
      if (c.source_toe >= 0) need(c.source_toe);
    }
    for (int j = ns - 1; j >= 0; --j)
      if (needed[j] && plan.source_parents[j] >= 0) needed[plan.source_parents[j]] = 1;
    for (int j = 0; j < ns; ++j) {
      if (needed[j]) plan.source_fk_joints.push_back(j);
      if (driver[j]) plan.source_drivers.push_back(j);
    }
  }
  plan.target_rotation_used.assign(nt, 0);
  for (int j = 0; j < nt; ++j)
    if (plan.driver[j] >= 0 && plan.target_parents[j] >= 0) plan.target_rotation_used[plan.target_parents[j]] = 1;
  plan.target_world_late.assign(nt, 0);
  {
    auto use = [&](int j) {
      if (j >= 0 && j < nt) plan.target_world_late[j] = 1;
    };
    use(plan.target_pelvis);
    for (int j : plan.target_feet) use(j);
    for (int j : plan.ik_joints) use(j);
    for (const auto& c : plan.ik_chains) use(c.target_toe);
    for (const auto& c : plan.controls) use(c.joint), use(c.limb);
    for (const auto& a : plan.attachments) use(a.joint), use(a.to);
    for (int j = nt - 1; j >= 0; --j)
      if (plan.target_world_late[j] && plan.target_parents[j] >= 0) plan.target_world_late[plan.target_parents[j]] = 1;
  }
  plan.target_world_used = plan.target_rotation_used;
  for (int j = 0; j < nt; ++j) plan.target_world_used[j] |= plan.target_world_late[j];
  for (int j = nt - 1; j >= 0; --j)
    if (plan.target_world_used[j] && plan.target_parents[j] >= 0) plan.target_world_used[plan.target_parents[j]] = 1;
  // The control standing in for each virtual chain end (its first control, as the frame reads it).
  for (auto& chain : plan.ik_chains) {
    chain.virtual_control = -1;
    if (!chain.virtual_end || chain.count <= 0) continue;
    const int end = plan.ik_joints[chain.first + chain.count - 1];
    for (size_t c = 0; c < plan.controls.size() && chain.virtual_control < 0; ++c)
      if (plan.controls[c].joint == end) chain.virtual_control = static_cast<int>(c);
  }
  apply_settings(plan, settings);
  return plan;
}

}  // namespace

Result<RetargetPlan> compile_plan(const Rig& source, const Rig& target, const ChainMapping& mapping,
                                  const RetargetSettings& settings, const Clip* source_clip) {
  try {
    RetargetPlan plan = compile(source, target, mapping, settings, source_clip);
    if (Status valid = validate(plan); !valid) return valid.error();
    return plan;
  } catch (const Error& e) {
    return e;
  }
}

void apply_settings(RetargetPlan& plan, const RetargetSettings& settings) {
  for (auto& chain : plan.ik_chains) {
    const ChainSettings& cs = settings.for_chain(chain.name);
    // Auto: the legs, except between two files of one rig, where imitation is already exact.
    chain.solve = cs.ik == IkMode::kOn || (cs.ik == IkMode::kAuto && chain.leg && !plan.same_rig);
    chain.solver = cs.solver;
    chain.iterations = cs.iterations;
    chain.tolerance = cs.tolerance;
    chain.d = cs.d;
    chain.anchor = cs.anchor == Anchor::kAuto ? Anchor::kContact : cs.anchor;
    chain.plant = chain.solve && cs.plant;
    chain.blend_frames = std::max(0, cs.blend_frames);
    chain.toe_floor = chain.plant && cs.toe_floor && chain.target_toe >= 0 && chain.source_toe >= 0;
  }
  const RootMotionSettings& rm = settings.root;
  plan.root_rules.foot_contact = rm.foot_contact && !plan.same_rig && !plan.target_feet.empty() && !plan.source_feet.empty();
  plan.root_rules.follow_plants = rm.follow_plants;
  plan.root_rules.in_place = rm.in_place;
  plan.root_rules.horizontal_scale = rm.horizontal_scale;
  plan.root_rules.vertical_scale = rm.vertical_scale;
}

Status validate(const RetargetPlan& p) {
  const int ns = p.source_joints, nt = p.target_joints;
  auto bad = [](const std::string& what) { return Status(Error("RetargetPlan: " + what, ErrorCode::kInvalidPlan)); };
  auto sized = [](const auto& table, int n) { return table.size() == static_cast<size_t>(n); };
  auto in = [](int j, int n) { return j >= 0 && j < n; };
  if (ns <= 0 || nt <= 0) return bad("no joints");
  if (!sized(p.source_parents, ns) || !sized(p.source_bind_inverse, ns) || !sized(p.source_rest_translation, ns))
    return bad("source tables do not have source_joints entries");
  if (!sized(p.target_parents, nt) || !sized(p.target_rest_local, nt) || !sized(p.driver, nt) || !sized(p.chord_to, nt) ||
      !sized(p.chord_rest, nt) || !sized(p.post, nt) || !sized(p.chord_from_next, nt) || !sized(p.chord_to_next, nt) ||
      !sized(p.chord_from_t, nt) || !sized(p.chord_to_t, nt))
    return bad("target tables do not have target_joints entries");
  if (!sized(p.target_preorder, nt) || !sized(p.target_preorder_end, nt) || !sized(p.target_subtree_last, nt) ||
      !sized(p.target_rest_matrix, nt) || !sized(p.target_rotation_used, nt) || !sized(p.target_world_used, nt) ||
      !sized(p.target_world_late, nt))
    return bad("derived target tables do not have target_joints entries (compile_plan fills them)");
  if (p.target_ancestor.size() != 1) return bad("target_ancestor must hold one matrix");
  for (int j = 0; j < ns; ++j)
    if (p.source_parents[j] >= j || p.source_parents[j] < -1)
      return bad("source joint " + std::to_string(j) + " is stored before its parent");
  for (int j = 0; j < nt; ++j) {
    const std::string joint = "target joint " + std::to_string(j);
    if (p.target_parents[j] >= j || p.target_parents[j] < -1) return bad(joint + " is stored before its parent");
    if (p.driver[j] < -1 || p.driver[j] >= ns || p.chord_to[j] < -1 || p.chord_to[j] >= ns) return bad(joint + ": driver out of range");
    if (p.chord_to[j] >= 0 && p.driver[j] < 0) return bad(joint + ": a chord without a driver");
    if (p.chord_from_next[j] < -1 || p.chord_from_next[j] >= ns || p.chord_to_next[j] < -1 || p.chord_to_next[j] >= ns)
      return bad(joint + ": chord end out of range");
    if ((p.chord_from_next[j] >= 0 || p.chord_to_next[j] >= 0) && p.chord_to[j] < 0) return bad(joint + ": a chord end without a chord");
    if (p.target_subtree_last[j] < j || p.target_subtree_last[j] >= nt || p.target_preorder[j] < 0 ||
        p.target_preorder_end[j] < p.target_preorder[j] || p.target_preorder_end[j] >= nt)
      return bad(joint + ": subtree tables out of range");
    const int parent = p.target_parents[j];
    if (parent >= 0 && (p.target_preorder[j] <= p.target_preorder[parent] || p.target_preorder[j] > p.target_preorder_end[parent] ||
                        j > p.target_subtree_last[parent]))
      return bad(joint + ": outside its parent's subtree tables");
    if (p.target_depth_first && p.target_preorder[j] != j) return bad("target_depth_first, but " + joint + " is not in preorder");
  }
  if (!in(p.source_pelvis, ns) || !in(p.target_pelvis, nt)) return bad("pelvis out of range");
  for (const auto& c : p.ik_chains) {
    if (c.first < 0 || c.count < 0 || static_cast<size_t>(c.first) + static_cast<size_t>(c.count) > p.ik_joints.size())
      return bad("IK chain " + c.name + " out of range");
    if (!in(c.source_root, ns) || !in(c.source_end, ns)) return bad("IK chain " + c.name + ": source joints out of range");
    if (c.virtual_control < -1 || c.virtual_control >= static_cast<int>(p.controls.size()))
      return bad("IK chain " + c.name + ": virtual-end control out of range");
    if (c.anchor == Anchor::kAuto) return bad("IK chain " + c.name + ": anchor not resolved (apply_settings)");
    if (c.iterations < 0 || !(c.tolerance >= 0.0f)) return bad("IK chain " + c.name + ": negative iterations or tolerance");
  }
  for (int j : p.ik_joints)
    if (!in(j, nt)) return bad("IK joint out of range");
  for (const auto& c : p.controls)
    if (!in(c.joint, nt) || !in(c.limb, nt)) return bad("control joint out of range");
  for (const auto& a : p.attachments)
    if (!in(a.joint, nt) || !in(a.to, nt) || a.joint == a.to) return bad("attached joint out of range");
  for (int j : p.source_contact_joints)
    if (!in(j, ns)) return bad("source contact joint out of range");
  if (p.source_foot_rest.size() != p.source_feet.size() || p.target_foot_rest.size() != p.target_feet.size())
    return bad("foot rest heights do not match the feet");
  for (int j : p.source_feet)
    if (!in(j, ns)) return bad("source foot out of range");
  for (int j : p.target_feet)
    if (!in(j, nt)) return bad("target foot out of range");
  for (int j : p.source_fk_joints)
    if (!in(j, ns)) return bad("source FK joint out of range");
  for (int j : p.source_drivers)
    if (!in(j, ns)) return bad("source driver out of range");
  return ok_status();
}

}  // namespace chainshift
