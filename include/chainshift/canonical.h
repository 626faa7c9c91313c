// The canonical character frame (docs/method.md §1): a rotation, a ground origin and a scale that put a
// character at up = +Y, forward = +Z, left = +X, height = 1, whatever its file's axes and units.
//
// Heuristics, in order (measured on every file under tests/data: README "Canonical frames"):
// - Up: the file's convention after node transforms (+Y for glTF and BVH) unless overridden.
// - Left: the normal of the skeleton's mirror-symmetry plane. Candidate planes bisect the sub-trees
//   of any two siblings of the same shape; a plane costs the mean distance (capped at 10 % of
//   height) from each joint's mirror image to the nearest joint of the same sub-tree shape. The
//   cheapest wins and its normal is refitted from the joints that mirror onto each other. A
//   quadruped's front and hind legs look alike, but the plane between them maps the head onto the
//   tail and loses by itself. Pole-target-like controls (leaves hanging from the root or its child,
//   far from their parent and from every other joint) take no part.
// - Forward = left x up, its sign by a vote of physical cues along it, each in heights and clamped
//   to [-1, 1]: feet (short bones near the floor point forward: toes ahead of ankles and IK paws);
//   knees of an upright body (the first leg joint a fifth of the way down lies ahead of the
//   hip-ankle line); for a long body, the end of its midline (the joints that are their own mirror
//   image) that stands higher is the head; pole targets lie ahead of the body. When the votes sum
//   to less than 0.02, the joints' left/right names break the tie; failing that, the file's +Z.
//   No world axis takes part otherwise, so the frame turns with the character.
// - Left and forward snap to a world axis when within 2 degrees of it (docs/method.md §1 says 15; but a
//   character turned by less than the snap angle would be snapped back, breaking the invariance
//   under any turn about up).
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
