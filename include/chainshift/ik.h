// IK solvers on a chain of points (docs/method.md §5). They move positions only; the retargeter turns the
// result back into rotations with a minimal swing per joint, which keeps each joint's twist.
//
// All take the chain as points p[0..n] (p[0] is the fixed chain root, p[n] the end effector) with
// bone lengths |p[k+1] - p[k]| preserved, a goal, and tolerances relative to the chain length, so a
// chain in centimetres behaves like one in metres. None produces NaN: zero-length bones, goals at
// the root and parallel or antiparallel vectors are handled. An unreachable goal gives a straight
// chain pointing at it.
#pragma once

#include <span>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace chainshift {

enum class Solver { kFabrik, kCcd, kJacobian };

struct IkParams {
  int iterations = 16;
  float tolerance = 1e-4f;  // fraction of the chain length
  float damping = 0.05f;    // Jacobian DLS damping, fraction of the chain length
};

// Returns the number of iterations used. `points` is updated in place; `lengths` has n entries.
int solve_fabrik(std::span<glm::vec3> points, std::span<const float> lengths, const glm::vec3& goal, const IkParams& params);
int solve_ccd(std::span<glm::vec3> points, std::span<const float> lengths, const glm::vec3& goal, const IkParams& params);
int solve_jacobian(std::span<glm::vec3> points, std::span<const float> lengths, const glm::vec3& goal, const IkParams& params);
int solve_ik(Solver solver, std::span<glm::vec3> points, std::span<const float> lengths, const glm::vec3& goal,
             const IkParams& params);

// The rotation taking direction a onto direction b by the shortest arc (identity for zero vectors;
// a half turn about a perpendicular axis when antiparallel).
glm::quat shortest_arc(const glm::vec3& a, const glm::vec3& b);

}  // namespace chainshift
