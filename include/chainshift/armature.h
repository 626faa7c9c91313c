// Armature setup (docs/method.md §2): kinematic chains built automatically on any skeleton, control bones,
// IK-style control joints, and hand edits from an armature file.
#pragma once

#include <string>
#include <vector>

#include "chainshift/character.h"
#include "chainshift/error.h"

namespace chainshift {

struct Chain {
  std::string name;         // after its first (root-side) joint, unless renamed
  std::vector<int> joints;  // skeleton joint indices, chain root first
  int virtual_end = -1;     // an IK-style control joint that acts as the chain's last joint, or -1
  int parent_chain = -1;    // the chain holding the parent of joints[0] (-1 for the root chain)
  float length = 0.0f;      // |C|: rest bone lengths from the root to the end (virtual end included), file units

  // The last joint, virtual end included.
  int end() const { return virtual_end >= 0 ? virtual_end : joints.back(); }
  // Joints with the virtual end appended.
  std::vector<int> nodes() const;
};

struct Armature {
  std::vector<Chain> chains;  // hierarchy order (parents first); chains[0] is the root chain
  int pelvis = 0;             // the root chain's last joint
  // Per joint: 1 when it is a control bone (deforms nothing, no deforming descendant; skipped).
  std::vector<std::uint8_t> control_bone;
  // Per joint: the limb joint an IK-style control joint follows rigidly, or -1.
  std::vector<int> control_attach;
  // Per joint (or empty: none): the joint a limb is attached to in place of its parent, or -1. A limb
  // whose parent is far away while a sibling sits next to it (thighs hanging from a root at the
  // floor, beside the pelvis) hangs from that sibling for the chains, and retargeting moves it
  // rigidly with that sibling: the long offset to the real parent is no bone (docs/method.md §2).
  std::vector<int> attach_parent;

  int find_chain(const std::string& name) const;
  // attach_parent[joint] when set, else the skeleton's parent.
  int parent_of(const Skeleton& skeleton, int joint) const;
  // The chain that contains `joint` (virtual ends included), or -1.
  int chain_of(int joint) const;
};

// What the armature file says: {"chains":[{"name","root","end"}], "controls":[names],
// "attach":{"control joint":"limb joint"}, "rename":{"old chain":"new chain"}}. Every part optional.
struct ArmatureEdits {
  struct HandChain {
    std::string name, root, end;
  };
  std::vector<HandChain> chains;  // when non-empty, replaces the automatic chains
  std::vector<std::string> controls;
  std::vector<std::pair<std::string, std::string>> attach;
  std::vector<std::pair<std::string, std::string>> rename;
};

struct ArmatureOptions {
  // Skip control bones. Only meaningful when the file has meshes (or `reference` is given).
  bool skip_control_bones = true;
  // Detect IK-style control joints from the character's own clips (docs/method.md §2).
  bool detect_control_joints = true;
  // A skinned file of the same rig: joints it lacks, or that are control bones in it, are control
  // bones here (KayKit's animation file carries `handslot` joints its mannequin lacks).
  const Skeleton* reference = nullptr;
  ArmatureEdits edits;
};

// Recomputes what follows from the chains' joint lists (parent_chain, length, pelvis) after they
// were edited, and sorts them into hierarchy order. Errors: a chain is empty, a joint is in two
// chains, or two chains share a name.
Status finalize_chains(const Skeleton& skeleton, Armature& armature, const std::string& source);

// Builds the chains. Errors (naming `character.path`): the edits name unknown joints, or a hand
// chain's root is not an ancestor of its end.
Result<Armature> build_armature(const Character& character, const ArmatureOptions& options = {});

}  // namespace chainshift
