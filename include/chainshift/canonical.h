// The canonical character frame (METHOD §1): a rotation, a ground origin and a scale that put a
// character at up = +Y, forward = +Z, left = +X, height = 1, whatever its file's axes and units.
//
// Heuristics, in order:
// - Up: the file's convention after node transforms (+Y for glTF and BVH) unless overridden.
// - Left: from mirror-image sibling sub-trees of the chains (legs, arms; a quadruped's two leg
//   pairs): sibling sub-trees of equal shape give lateral vectors between corresponding joints; they
//   are summed, weighted by their length so limbs outvote fingers, in the plane normal to up.
// - Forward = left x up, its sign from physical cues on the legs (chains that descend at least 20 %
//   of height to within 5 % of the ground; ankle = the first joint in the lowest third of the
//   descent): knees (joints above the ankle) lie ahead of the line between their neighbours and the
//   bones past the ankle (feet, toes) point forward; for a character longer than tall (a quadruped),
//   its highest joint (the head) lies ahead of the pelvis. When the cues sum to less than 1 % of
//   height, the file convention (+Z) decides.
// - Left and forward snap to a world axis when within 2 degrees of it. (METHOD §1 says 15; but a
//   character turned by less than the snap angle would be snapped back, breaking the invariance
//   under any turn about up. The bundled mirror axes are within 0.22 degrees of an axis.)
// - Origin: the pelvis projected onto the level of the lowest rest joint. Scale: 1 / height, where
//   height is the extent of the rest joints along up (End Sites excluded).
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "chainshift/armature.h"

namespace chainshift {

struct CanonicalOptions {
  std::optional<glm::vec3> up;       // world direction of the character's up
  std::optional<glm::vec3> forward;  // world direction the character faces
  // Metres per file unit, when the caller knows better than the file (reporting only: the
  // canonical frame divides by the height whatever the units).
  std::optional<float> units;
};

struct CanonicalFrame {
  glm::vec3 up{0, 1, 0}, forward{0, 0, 1}, left{1, 0, 0};  // world directions
  glm::mat3 rotation{1.0f};    // world -> canonical axes: rows left, up, forward
  glm::vec3 origin{0.0f};      // world position of the canonical origin
  float height = 1.0f;         // world units
  float metres_per_unit = 1.0f;
  bool forward_from_cue = false;  // false: fell back to the file convention or an override
  // Mean distance from each joint's mirror image to its nearest look-alike, in heights (0: a perfect
  // mirror; see symmetry_normal in canonical.cpp).
  float symmetry_cost = 0.0f;
  // The facing cues and what each voted, in heights along the chosen forward axis before its sign
  // was taken: toes, knees, head, poles (and names when geometry left a tie).
  std::vector<std::pair<std::string, float>> facing_votes;
  std::vector<std::string> notes;

  glm::vec3 point(const glm::vec3& world) const { return rotation * (world - origin) / height; }
  glm::vec3 direction(const glm::vec3& world) const { return rotation * world; }
};

CanonicalFrame canonical_frame(const Skeleton& skeleton, const Armature& armature, const CanonicalOptions& options = {});

// Parses "+y", "-Z", "x" into a unit axis. Empty on bad input.
std::optional<glm::vec3> parse_axis(const std::string& text);

}  // namespace chainshift
