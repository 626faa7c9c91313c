// Skeleton: the joint hierarchy of one character, its rest (bind) pose and forward kinematics.
//
// Joints are stored parent-before-child (parents[j] < j, the root has parent -1), so every pass
// over the hierarchy is one forward loop. Units are the file's own (metres for glTF, whatever the
// BVH author used); nothing here rescales.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace chainshift {

// A local transform, applied as T * R * S.
struct Transform {
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // w, x, y, z
  glm::vec3 scale{1.0f};

  glm::mat4 matrix() const;
  // Splits an affine matrix without shear into T, R, S (negative determinant flips the X scale).
  static Transform from_matrix(const glm::mat4& m);
};

// A scene node above the skeleton root (Z_UP matrices, rotated or scaled armature nodes).
struct AncestorNode {
  std::string name;
  Transform rest;  // the node's default transform
};

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;  // parent index < child index; -1 for the root

  // Rest means bind (docs/method.md §0): rest_local[j] = B_parent^-1 * B_j; for the root W_anc^-1 * B_root.
  std::vector<Transform> rest_local;
  // The file's default node transforms: what a player shows for channels a clip does not key.
  // Equal to rest_local except where the file's node pose differs from its bind pose
  // (RobotExpressive: bind T-pose, nodes arms-down).
  std::vector<Transform> node_local;
  std::vector<glm::mat4> bind_world;  // B_j, in world space (ancestor nodes applied)
  std::vector<glm::mat4> offset;      // OM_j = B_j^-1 (world-space inverse bind matrix)
  // 1 when vertices are weighted to the joint or a mesh node hangs rigidly below it.
  std::vector<std::uint8_t> deforms;
  // 1 for BVH End Sites: leaf joints for FK, never chain joints, not counted in the height.
  std::vector<std::uint8_t> end_site;

  std::vector<AncestorNode> ancestors;  // root-most first; W_anc = product of their transforms
  glm::mat4 ancestor_world{1.0f};       // W_anc at rest
  bool has_meshes = false;              // the file has meshes (control bones are meaningful)

  int joint_count() const { return static_cast<int>(names.size()); }
  int find(std::string_view name) const;  // -1 when absent
  std::vector<int> children(int joint) const;

  // Checks the invariants above (sizes, parent order, finite values, unique names); throws
  // Error naming `source` and the joint.
  void validate(const std::string& source) const;
};

// Forward kinematics: global[j] = global[parent] * local[j]; global[root] = ancestor_world * local[root].
// `local` and `global` have joint_count() entries. No allocation.
void local_to_world(const Skeleton& skeleton, std::span<const Transform> local,
                    const glm::mat4& ancestor_world, std::span<glm::mat4> global);

// World-space rest (bind) joint positions.
std::vector<glm::vec3> rest_positions(const Skeleton& skeleton);

// Extent of the rest joints along +Y in world space, End Sites excluded (docs/method.md §0 "height").
float rest_height(const Skeleton& skeleton);

}  // namespace chainshift
