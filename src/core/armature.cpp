#include "chainshift/armature.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "chainshift/error.h"

namespace chainshift {

std::vector<int> Chain::nodes() const {
  std::vector<int> out = joints;
  if (virtual_end >= 0) out.push_back(virtual_end);
  return out;
}

int Armature::find_chain(const std::string& name) const {
  for (size_t c = 0; c < chains.size(); ++c)
    if (chains[c].name == name) return static_cast<int>(c);
  return -1;
}

int Armature::parent_of(const Skeleton& skeleton, int joint) const {
  if (joint >= 0 && static_cast<size_t>(joint) < attach_parent.size() && attach_parent[joint] >= 0) return attach_parent[joint];
  return skeleton.parents[joint];
}

int Armature::chain_of(int joint) const {
  for (size_t c = 0; c < chains.size(); ++c) {
    const Chain& ch = chains[c];
    if (ch.virtual_end == joint || std::find(ch.joints.begin(), ch.joints.end(), joint) != ch.joints.end())
      return static_cast<int>(c);
  }
  return -1;
}

namespace {

int joint_or_throw(const Skeleton& s, const std::string& file, const std::string& name, const std::string& what) {
  const int j = s.find(name);
  if (j < 0) throw Error(file + ": armature edit: " + what + " names unknown joint '" + name + "'");
  return j;
}

bool is_ancestor(const Skeleton& s, int ancestor, int joint) {
  for (int p = s.parents[joint]; p >= 0; p = s.parents[p])
    if (p == ancestor) return true;
  return false;
}

// Control bones (docs/method.md §2): with meshes, joints that deform nothing and have no deforming descendant.
std::vector<std::uint8_t> find_control_bones(const Skeleton& s) {
  const int n = s.joint_count();
  std::vector<std::uint8_t> deforming_below(n, 0);
  for (int j = n - 1; j >= 0; --j) {
    if (s.deforms[j]) deforming_below[j] = 1;
    if (deforming_below[j] && s.parents[j] >= 0) deforming_below[s.parents[j]] = 1;
  }
  std::vector<std::uint8_t> control(n, 0);
  for (int j = 0; j < n; ++j) control[j] = !s.end_site[j] && !deforming_below[j];
  return control;
}

struct Walker {
  const Skeleton& s;
  const std::vector<std::uint8_t>& skipped;  // control bones, End Sites, control joints
  const std::vector<int>* attach_parent = nullptr;  // limbs attached in place of their parent

  std::vector<int> effective_children(int j) const {
    std::vector<int> out;
    const bool attached = attach_parent && !attach_parent->empty();
    for (int c : s.children(j))
      if (!skipped[c] && (!attached || (*attach_parent)[c] < 0)) out.push_back(c);
    if (attached)
      for (int c = 0; c < s.joint_count(); ++c)
        if ((*attach_parent)[c] == j && !skipped[c]) out.push_back(c);
    return out;
  }
  // Root down to and including the first branching joint (or leaf).
  std::vector<int> root_chain() const {
    std::vector<int> chain{0};
    for (;;) {
      auto kids = effective_children(chain.back());
      if (kids.size() != 1) return chain;
      chain.push_back(kids[0]);
    }
  }
};

float rest_distance(const Skeleton& s, int a, int b) {
  return glm::length(glm::vec3(s.bind_world[a][3]) - glm::vec3(s.bind_world[b][3]));
}

// Offsets that are not bones (docs/method.md §2): a joint that hangs from a ground-level parent (its
// parent within a tenth of the height of the lowest joint) while standing a fifth of the height or
// more above it, and that has a sibling less than half that far from it, hangs from the nearest such
// sibling. The thighs of a rig whose root sits at the floor (rigify_human with its thighs under a new
// root: 0.9 m from it, 0.1 m from the pelvis) hang from the pelvis. A parent inside the body (a
// spine joint, a creature's body) never counts: there an offset is a bone, however long.
std::vector<int> find_attachments(const Skeleton& s, const std::vector<std::uint8_t>& skipped) {
  const int n = s.joint_count();
  const float height = rest_height(s);
  float lowest = 3.4e38f;
  for (int j = 0; j < n; ++j)
    if (!s.end_site[j]) lowest = std::min(lowest, s.bind_world[j][3].y);
  std::vector<int> attach(n, -1);
  if (height <= 0.0f) return attach;
  for (int j = 0; j < n; ++j) {
    const int p = s.parents[j];
    if (p < 0 || skipped[j]) continue;
    const float above = s.bind_world[j][3].y - s.bind_world[p][3].y;
    if (s.bind_world[p][3].y - lowest > 0.1f * height || above < 0.2f * height) continue;
    int best = -1;
    float nearest = 0.5f * rest_distance(s, j, p);
    for (int q : s.children(p))
      if (q != j && !skipped[q] && rest_distance(s, j, q) < nearest) nearest = rest_distance(s, j, q), best = q;
    attach[j] = best;
  }
  // A sibling that is attached itself is no place to hang from.
  for (int j = 0; j < n; ++j)
    if (attach[j] >= 0 && attach[attach[j]] >= 0) attach[j] = -1;
  return attach;
}

// IK-style control joints: children of root-chain joints (leaves, or with a short tail such as a toe) whose distance to one joint of another
// sub-tree stays constant over the character's own clips, and that the clips move by translation.
void detect_control_joints(const Character& ch, const std::vector<int>& root_chain, const std::vector<std::uint8_t>& skipped,
                           std::vector<int>& attach) {
  const Skeleton& s = ch.skeleton;
  const int n = s.joint_count();
  const float height = rest_height(s);
  if (height <= 0.0f || ch.clips.empty()) return;
  // Candidates: children of root-chain joints that carry at most a short tail of their own (an IK
  // paw with a toe: the Quaternius animals' `IKFrontLeg.L` > `FF.L`), at most two joints deep.
  std::vector<int> candidates;
  auto small_subtree = [&](int c) {
    for (int g : s.children(c)) {
      if (s.end_site[g]) continue;
      for (int gg : s.children(g))
        if (!s.end_site[gg]) return false;
    }
    return true;
  };
  for (int r : root_chain)
    for (int c : s.children(r)) {
      if (skipped[c] || attach[c] >= 0 || c == root_chain.back()) continue;
      if (small_subtree(c) && std::find(root_chain.begin(), root_chain.end(), c) == root_chain.end()) candidates.push_back(c);
    }
  if (candidates.empty()) return;
  // World positions over every frame of every clip.
  std::vector<std::vector<glm::vec3>> frames;
  std::vector<float> translation_motion(n, 0.0f);
  for (const Clip& clip : ch.clips) {
    const DenseClip d = sample_dense(s, clip);
    const std::vector<glm::mat4> w = world_transforms(s, d);
    for (int f = 0; f < d.frames; ++f) {
      std::vector<glm::vec3> p(n);
      for (int j = 0; j < n; ++j) {
        p[j] = glm::vec3(w[static_cast<size_t>(f) * n + j][3]);
        const glm::vec3 dt = d.local[static_cast<size_t>(f) * n + j].translation - s.node_local[j].translation;
        // Local translation in world units: scale by the parent's world scale.
        const glm::mat4& pw = s.parents[j] >= 0 ? w[static_cast<size_t>(f) * n + s.parents[j]] : d.ancestor_world[f];
        translation_motion[j] = std::max(translation_motion[j], glm::length(glm::vec3(pw * glm::vec4(dt, 0.0f))));
      }
      frames.push_back(std::move(p));
    }
  }
  // A control never follows another control (two paws that gallop together keep their distance).
  std::vector<std::uint8_t> in_candidate(n, 0);
  for (int c : candidates) {
    in_candidate[c] = 1;
    for (int g : s.children(c)) in_candidate[g] = 1;
  }
  for (int c : candidates) {
    if (translation_motion[c] < 0.01f * height) continue;  // not moved by translation: a rigid part
    std::set<int> siblings;
    for (int k : s.children(s.parents[c])) siblings.insert(k);
    for (int k = 0; k < n; ++k)
      if (in_candidate[k]) siblings.insert(k);
    float best = 0.01f * height;
    int best_joint = -1;
    for (int k = 0; k < n; ++k) {
      if (k == c || siblings.count(k) || is_ancestor(s, k, c) || is_ancestor(s, c, k) || s.end_site[k] || skipped[k]) continue;
      std::vector<float> dist(frames.size());
      for (size_t f = 0; f < frames.size(); ++f) dist[f] = glm::length(frames[f][c] - frames[f][k]);
      std::vector<float> sorted = dist;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const float median = sorted[sorted.size() / 2];
      for (float& x : dist) x = std::abs(x - median);
      const size_t p80 = std::min(dist.size() - 1, static_cast<size_t>(0.8 * static_cast<double>(dist.size())));
      std::nth_element(dist.begin(), dist.begin() + p80, dist.end());
      const float spread = dist[p80];
      if (spread < best || (spread == best && best_joint >= 0 && rest_distance(s, c, k) < rest_distance(s, c, best_joint))) {
        best = spread;
        best_joint = k;
      }
    }
    if (best_joint < 0) {
      // Clips that stretch the limb (the Quaternius dinosaurs' IK feet leave their legs by 12-42 %
      // of height on some frames) defeat the 80th-percentile test. An IK control is built where its
      // limb ends: take the nearest limb end (a joint with no chain children) in the rest pose,
      // within 35 % of height, when the clips keep the control at its rest distance from it at
      // least half of the time (median within 2 % of height).
      float nearest = 0.35f * height;
      int limb = -1;
      for (int k = 0; k < n; ++k) {
        if (k == c || siblings.count(k) || is_ancestor(s, k, c) || is_ancestor(s, c, k) || s.end_site[k] || skipped[k]) continue;
        bool limb_end = true;
        for (int g : s.children(k)) limb_end = limb_end && (skipped[g] || s.end_site[g]);
        if (limb_end && rest_distance(s, c, k) < nearest) nearest = rest_distance(s, c, k), limb = k;
      }
      if (limb >= 0) {
        std::vector<float> dist(frames.size());
        for (size_t f = 0; f < frames.size(); ++f) dist[f] = glm::length(frames[f][c] - frames[f][limb]);
        std::sort(dist.begin(), dist.end());
        const float rest = rest_distance(s, c, limb);
        if (std::abs(dist[dist.size() / 2] - rest) <= 0.02f * height) best_joint = limb;
      }
    }
    if (best_joint >= 0) attach[c] = best_joint;
  }
}

}  // namespace

namespace {

void finalize(const Skeleton& s, Armature& arm, const std::string& source) {
  if (arm.chains.empty()) throw Error(source + ": armature has no chains");
  std::stable_sort(arm.chains.begin(), arm.chains.end(), [](const Chain& a, const Chain& b) {
    return !a.joints.empty() && !b.joints.empty() && a.joints[0] < b.joints[0];
  });
  std::set<std::string> names;
  std::vector<int> owner(s.joint_count(), -1);
  for (size_t ci = 0; ci < arm.chains.size(); ++ci) {
    const Chain& c = arm.chains[ci];
    if (c.joints.empty()) throw Error(source + ": chain '" + c.name + "' has no joints");
    if (!names.insert(c.name).second) throw Error(source + ": two chains are named '" + c.name + "'");
    for (int j : c.nodes()) {
      if (j < 0 || j >= s.joint_count()) throw Error(source + ": chain '" + c.name + "' names a joint out of range");
      if (owner[j] >= 0)
        throw Error(source + ": joint '" + s.names[j] + "' is in chains '" + arm.chains[owner[j]].name + "' and '" + c.name + "'");
      owner[j] = static_cast<int>(ci);
    }
  }
  for (Chain& c : arm.chains) {
    const int parent = arm.parent_of(s, c.joints[0]);
    c.parent_chain = -1;
    for (int p = parent; p >= 0 && c.parent_chain < 0; p = arm.parent_of(s, p)) c.parent_chain = owner[p];
    const std::vector<int> nodes = c.nodes();
    c.length = 0.0f;
    for (size_t k = 1; k < nodes.size(); ++k) c.length += rest_distance(s, nodes[k - 1], nodes[k]);
  }
  arm.pelvis = arm.chains[0].joints.back();
}

Armature build(const Character& ch, const ArmatureOptions& opt) {
  const Skeleton& s = ch.skeleton;
  const int n = s.joint_count();
  const std::string& file = ch.path;
  Armature arm;
  arm.control_bone.assign(n, 0);
  arm.control_attach.assign(n, -1);
  if (opt.skip_control_bones) {
    if (opt.reference) {
      const std::vector<std::uint8_t> ref_control = opt.reference->has_meshes ? find_control_bones(*opt.reference)
                                                                              : std::vector<std::uint8_t>(opt.reference->joint_count(), 0);
      for (int j = 0; j < n; ++j) {
        const int r = opt.reference->find(s.names[j]);
        if (!s.end_site[j] && (r < 0 || ref_control[r])) arm.control_bone[j] = 1;
      }
    } else if (s.has_meshes) {
      arm.control_bone = find_control_bones(s);
    }
    if (arm.control_bone[0]) std::fill(arm.control_bone.begin(), arm.control_bone.end(), 0);  // nothing deforms: skip none
  }
  for (const auto& name : opt.edits.controls) arm.control_bone[joint_or_throw(s, file, name, "controls")] = 1;
  for (const auto& [control, limb] : opt.edits.attach) {
    const int c = joint_or_throw(s, file, control, "attach");
    arm.control_attach[c] = joint_or_throw(s, file, limb, "attach");
  }

  std::vector<std::uint8_t> skipped(n, 0);
  auto refresh_skipped = [&] {
    for (int j = 0; j < n; ++j) skipped[j] = s.end_site[j] || arm.control_bone[j] || arm.control_attach[j] >= 0;
  };
  refresh_skipped();
  if (opt.detect_control_joints) {
    // Each pass may lengthen the root chain (RobotExpressive: its feet hang from the root bone), which
    // brings new candidates; the chain only grows, so this ends.
    for (int pass = 0; pass < n; ++pass) {
      const std::vector<int> before = Walker{s, skipped}.root_chain();
      detect_control_joints(ch, before, skipped, arm.control_attach);
      refresh_skipped();
      if (Walker{s, skipped}.root_chain() == before) break;
    }
  }
  arm.attach_parent = find_attachments(s, skipped);
  if (std::none_of(arm.attach_parent.begin(), arm.attach_parent.end(), [](int a) { return a >= 0; })) arm.attach_parent.clear();
  const Walker walk{s, skipped, &arm.attach_parent};

  if (!opt.edits.chains.empty()) {
    for (const auto& hand : opt.edits.chains) {
      const int root = joint_or_throw(s, file, hand.root, "chain '" + hand.name + "' root");
      const int end = joint_or_throw(s, file, hand.end, "chain '" + hand.name + "' end");
      if (root != end && !is_ancestor(s, root, end))
        throw Error(file + ": armature edit: chain '" + hand.name + "': root '" + hand.root + "' is not an ancestor of end '" + hand.end + "'");
      Chain c;
      c.name = hand.name.empty() ? hand.root : hand.name;
      for (int j = end; j != root; j = s.parents[j]) c.joints.push_back(j);
      c.joints.push_back(root);
      std::reverse(c.joints.begin(), c.joints.end());
      arm.chains.push_back(std::move(c));
    }
    std::stable_sort(arm.chains.begin(), arm.chains.end(), [](const Chain& a, const Chain& b) { return a.joints[0] < b.joints[0]; });
  } else {
    Chain root;
    root.joints = walk.root_chain();
    arm.chains.push_back(root);
    std::vector<int> starts = walk.effective_children(root.joints.back());
    // Breadth of work is small; collect chains depth-first, then sort into hierarchy order.
    while (!starts.empty()) {
      const int start = starts.back();
      starts.pop_back();
      Chain c;
      c.joints.push_back(start);
      for (;;) {
        const auto kids = walk.effective_children(c.joints.back());
        if (kids.size() == 1) {
          c.joints.push_back(kids[0]);
          continue;
        }
        starts.insert(starts.end(), kids.begin(), kids.end());
        break;
      }
      arm.chains.push_back(std::move(c));
    }
    std::sort(arm.chains.begin() + 1, arm.chains.end(), [](const Chain& a, const Chain& b) { return a.joints[0] < b.joints[0]; });
  }
  for (Chain& c : arm.chains) c.name = c.name.empty() ? s.names[c.joints[0]] : c.name;
  arm.pelvis = arm.chains[0].joints.back();

  // Control joints become the virtual last joint of the chain holding their limb joint.
  for (int j = 0; j < n; ++j) {
    if (arm.control_attach[j] < 0) continue;
    const int c = arm.chain_of(arm.control_attach[j]);
    if (c >= 0 && arm.chains[c].virtual_end < 0) arm.chains[c].virtual_end = j;
  }
  for (const auto& [from, to] : opt.edits.rename) {
    const int c = arm.find_chain(from);
    if (c < 0) throw Error(file + ": armature edit: rename names unknown chain '" + from + "'");
    arm.chains[c].name = to;
  }
  finalize(s, arm, file);
  return arm;
}

}  // namespace

Status finalize_chains(const Skeleton& skeleton, Armature& armature, const std::string& source) {
  try {
    finalize(skeleton, armature, source);
    return ok_status();
  } catch (const Error& e) {
    return e;
  }
}

Result<Armature> build_armature(const Character& character, const ArmatureOptions& options) {
  try {
    return build(character, options);
  } catch (const Error& e) {
    return e;
  }
}

}  // namespace chainshift
