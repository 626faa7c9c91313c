// Test helpers that change how a character is stored without changing what it is: a world
// transform above the skeleton, joint renaming and a different (still valid) depth-first order, and
// skeletons built by hand. Used to check that chains, canonical frames and mappings do not depend on
// axes, units, names or sibling order (docs/method.md §1, §7.1, §7.4).
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "chainshift/armature.h"
#include "chainshift/character.h"
#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "../test_util.h"

namespace chainshift::testing {

inline Character load_or_fail(const std::string& name) {
  Result<Character> r = io::load_character(data_path(name));
  if (!r.ok()) ADD_FAILURE() << r.error().what();
  return std::move(r).take();
}

// The character with a scene node `world` prepended above everything it had: rest, bind, offsets
// and every clip frame move by `world` (rotation and uniform scale only, so the node's T/R/S holds
// it exactly). Channels on ancestor nodes are shifted by one (the new node is ancestor 0).
inline Character with_world_transform(Character ch, const glm::mat4& world, const std::string& node_name = "TestWorld") {
  Skeleton& s = ch.skeleton;
  const Transform node = Transform::from_matrix(world);
  const glm::mat4 m = node.matrix();
  s.ancestors.insert(s.ancestors.begin(), AncestorNode{node_name, node});
  s.ancestor_world = m * s.ancestor_world;
  const glm::mat4 inv = glm::inverse(m);
  for (glm::mat4& b : s.bind_world) b = m * b;
  for (glm::mat4& o : s.offset) o = o * inv;
  for (Clip& clip : ch.clips)
    for (Channel& c : clip.channels)
      if (c.target < 0) --c.target;
  ch.asset.reset();  // the io layer's node tables no longer describe this skeleton
  return ch;
}

inline glm::mat4 rotation_about(const glm::vec3& axis, float degrees) {
  return glm::rotate(glm::mat4(1.0f), glm::radians(degrees), axis);
}
inline glm::mat4 uniform_scale(float k) { return glm::scale(glm::mat4(1.0f), glm::vec3(k)); }
// Rotates the world so that +Y goes to +Z (a Y-up file seen as Z-up; forward +Z goes to -Y).
inline glm::mat4 y_up_to_z_up() { return rotation_about({1, 0, 0}, 90.0f); }

// A relabelled copy: joints renamed and stored in another depth-first order.
struct Relabelled {
  Character character;
  std::vector<int> old_of_new;  // original index of each new joint
  std::vector<int> new_of_old;
};

// Renames every joint to `prefix` + a number unrelated to its original index and stores the
// joints in depth-first order with siblings visited in reverse. Parents, every per-joint table and
// clip channel targets are remapped; the character is the same.
inline Relabelled renamed_and_reordered(const Character& in, const std::string& prefix = "j") {
  const Skeleton& s = in.skeleton;
  const int n = s.joint_count();
  Relabelled out;
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    out.old_of_new.push_back(j);
    for (int c : s.children(j)) stack.push_back(c);  // last child popped first
  }
  EXPECT_EQ(static_cast<int>(out.old_of_new.size()), n);
  out.new_of_old.assign(n, -1);
  for (int k = 0; k < n; ++k) out.new_of_old[out.old_of_new[k]] = k;

  out.character = in;
  Character& ch = out.character;
  Skeleton& t = ch.skeleton;
  for (int k = 0; k < n; ++k) {
    const int o = out.old_of_new[k];
    // Numbers run backwards through the original order, so neither names nor numbers line up.
    t.names[k] = prefix + std::to_string(7 * n - 3 * o);
    t.parents[k] = s.parents[o] < 0 ? -1 : out.new_of_old[s.parents[o]];
    t.rest_local[k] = s.rest_local[o];
    t.node_local[k] = s.node_local[o];
    t.bind_world[k] = s.bind_world[o];
    t.offset[k] = s.offset[o];
    t.deforms[k] = s.deforms[o];
    t.end_site[k] = s.end_site[o];
  }
  for (Clip& clip : ch.clips)
    for (Channel& c : clip.channels)
      if (c.target >= 0 && c.target < n) c.target = out.new_of_old[c.target];
  ch.asset.reset();
  t.validate("relabelled " + in.path);
  return out;
}

// ---- Skeletons built by hand ----

struct JointSpec {
  std::string name;
  std::string parent;   // empty for the root
  glm::vec3 offset{0};  // rest translation from the parent (world axes: no rotations)
  bool deforms = true;
  bool end_site = false;
};

// A character from joint specs listed parents first: rest = node = translation only, bind by FK,
// offsets inverted, no clips.
inline Character hand_built(const std::vector<JointSpec>& specs, bool has_meshes, const std::string& path = "handmade.glb") {
  Character ch;
  ch.path = path;
  Skeleton& s = ch.skeleton;
  for (const JointSpec& j : specs) {
    const int parent = j.parent.empty() ? -1 : s.find(j.parent);
    EXPECT_TRUE(j.parent.empty() || parent >= 0) << "spec lists '" << j.name << "' before its parent '" << j.parent << "'";
    Transform local;
    local.translation = j.offset;
    s.names.push_back(j.name);
    s.parents.push_back(parent);
    s.rest_local.push_back(local);
    s.node_local.push_back(local);
    s.bind_world.push_back((parent < 0 ? s.ancestor_world : s.bind_world[parent]) * local.matrix());
    s.offset.push_back(glm::inverse(s.bind_world.back()));
    s.deforms.push_back(j.deforms ? 1 : 0);
    s.end_site.push_back(j.end_site ? 1 : 0);
  }
  s.has_meshes = has_meshes;
  s.validate(path);
  return ch;
}

// Chain names and joint lists, chain root first, virtual ends included.
struct ChainSpec {
  std::string name;
  std::vector<std::string> joints;
  bool operator==(const ChainSpec&) const = default;
};

inline std::vector<ChainSpec> chain_specs(const Skeleton& s, const Armature& a) {
  std::vector<ChainSpec> out;
  for (const Chain& c : a.chains) {
    ChainSpec spec{c.name, {}};
    for (int j : c.nodes()) spec.joints.push_back(s.names[j]);
    out.push_back(std::move(spec));
  }
  return out;
}

inline std::ostream& operator<<(std::ostream& os, const ChainSpec& c) {
  os << c.name << ":";
  for (const auto& j : c.joints) os << " " << j;
  return os;
}

// A mapping as the original joint index of each target chain's source chain root (-1: unmatched),
// one entry per target chain, so mappings of relabelled sources compare by joint identity.
inline std::vector<int> mapping_by_joint(const ChainMapping& m, const Rig& source, const std::vector<int>& source_old_of_new = {}) {
  std::vector<int> out;
  for (const ChainPair& p : m.pairs) {
    if (p.source_chain < 0) {
      out.push_back(-1);
      continue;
    }
    const int j = source.armature.chains[p.source_chain].joints[0];
    out.push_back(source_old_of_new.empty() ? j : source_old_of_new[j]);
  }
  return out;
}

}  // namespace chainshift::testing
