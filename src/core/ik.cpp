#include "chainshift/ik.h"

#include <algorithm>
#include <cmath>

#include <glm/gtc/quaternion.hpp>

namespace chainshift {

glm::quat shortest_arc(const glm::vec3& a, const glm::vec3& b) {
  const float la = glm::length(a), lb = glm::length(b);
  if (la < 1e-20f || lb < 1e-20f || !std::isfinite(la) || !std::isfinite(lb)) return glm::quat(1, 0, 0, 0);
  const glm::vec3 u = a / la, v = b / lb;
  const float d = glm::dot(u, v);
  if (d < -0.999999f) {
    glm::vec3 axis = glm::cross(glm::vec3(1, 0, 0), u);
    if (glm::length(axis) < 1e-3f) axis = glm::cross(glm::vec3(0, 1, 0), u);
    return glm::angleAxis(glm::pi<float>(), glm::normalize(axis));
  }
  const glm::vec3 c = glm::cross(u, v);
  return glm::normalize(glm::quat(1.0f + d, c.x, c.y, c.z));
}

namespace {

float total_length(std::span<const float> lengths) {
  float s = 0.0f;
  for (float l : lengths) s += l;
  return s;
}

glm::vec3 direction_or(const glm::vec3& v, const glm::vec3& fallback) {
  const float l = glm::length(v);
  return l > 1e-20f ? v / l : fallback;
}

// Straight chain from the root toward the goal (or along the current root-to-end line).
void straighten(std::span<glm::vec3> p, std::span<const float> lengths, const glm::vec3& goal) {
  const glm::vec3 fallback = direction_or(p.back() - p.front(), glm::vec3(0, 1, 0));
  const glm::vec3 dir = direction_or(goal - p.front(), fallback);
  for (size_t k = 0; k + 1 < p.size(); ++k) p[k + 1] = p[k] + dir * lengths[k];
}

// The cases every solver shares: an empty or zero-length chain (nothing to do) and an unreachable
// goal (a straight chain pointing at it). Returns the iterations used, or -1 when the solver must run.
int trivial_cases(std::span<glm::vec3> p, std::span<const float> lengths, const glm::vec3& goal, float& reach) {
  if (lengths.empty()) return 0;
  reach = total_length(lengths);
  if (reach <= 0.0f) return 0;
  if (glm::length(goal - p[0]) >= reach) {
    straighten(p, lengths, goal);
    return 1;
  }
  return -1;
}

}  // namespace

int solve_fabrik(std::span<glm::vec3> p, std::span<const float> lengths, const glm::vec3& goal, const IkParams& params) {
  const size_t n = lengths.size();
  float reach = 0.0f;
  if (const int done = trivial_cases(p, lengths, goal, reach); done >= 0) return done;
  const glm::vec3 root = p[0];
  const float tol = params.tolerance * reach;
  int it = 0;
  for (; it < params.iterations; ++it) {
    if (glm::length(p[n] - goal) <= tol) break;
    p[n] = goal;
    for (size_t k = n; k-- > 0;) {
      const glm::vec3 d = direction_or(p[k] - p[k + 1], direction_or(p[k] - root, glm::vec3(0, 1, 0)));
      p[k] = p[k + 1] + d * lengths[k];
    }
    p[0] = root;
    for (size_t k = 0; k < n; ++k) {
      const glm::vec3 d = direction_or(p[k + 1] - p[k], direction_or(goal - p[k], glm::vec3(0, 1, 0)));
      p[k + 1] = p[k] + d * lengths[k];
    }
  }
  return it;
}

int solve_ccd(std::span<glm::vec3> p, std::span<const float> lengths, const glm::vec3& goal, const IkParams& params) {
  const size_t n = lengths.size();
  float reach = 0.0f;
  if (const int done = trivial_cases(p, lengths, goal, reach); done >= 0) return done;
  const float tol = params.tolerance * reach;
  int it = 0;
  for (; it < params.iterations; ++it) {
    if (glm::length(p[n] - goal) <= tol) break;
    for (size_t k = n; k-- > 0;) {
      if (lengths[k] <= 0.0f && k + 1 < n) continue;
      const glm::quat r = shortest_arc(p[n] - p[k], goal - p[k]);
      for (size_t m = k + 1; m <= n; ++m) p[m] = p[k] + r * (p[m] - p[k]);
    }
  }
  return it;
}

int solve_jacobian(std::span<glm::vec3> p, std::span<const float> lengths, const glm::vec3& goal, const IkParams& params) {
  const size_t n = lengths.size();
  float reach = 0.0f;
  if (const int done = trivial_cases(p, lengths, goal, reach); done >= 0) return done;
  const float tol = params.tolerance * reach;
  const float lambda = params.damping * reach;
  const float max_step = 0.25f * reach;
  int it = 0;
  // Ball joints: three rotation axes per joint. J J^T is 3x3, so the damped solve stays tiny:
  // dtheta = J^T (J J^T + lambda^2 I)^-1 e.
  const int iterations = params.iterations * 4;  // DLS takes smaller steps than FABRIK
  for (; it < iterations; ++it) {
    glm::vec3 e = goal - p[n];
    if (glm::length(e) <= tol) break;
    if (glm::length(e) > max_step) e *= max_step / glm::length(e);
    glm::mat3 jjt(0.0f);
    for (size_t k = 0; k < n; ++k) {
      const glm::vec3 r = p[n] - p[k];
      // Columns a x r for a = x, y, z form the skew matrix [r]x^T; sum of col col^T = |r|^2 I - r r^T.
      jjt += glm::mat3(glm::dot(r, r)) - glm::outerProduct(r, r);
    }
    const glm::mat3 a = jjt + glm::mat3(lambda * lambda);
    if (std::abs(glm::determinant(a)) < 1e-30f) break;
    const glm::vec3 y = glm::inverse(a) * e;
    // Joint k's rotation vector: J_k^T y = r_k x y (since (a x r) . y = a . (r x y)).
    for (size_t k = 0; k < n; ++k) {
      const glm::vec3 w = glm::cross(p[n] - p[k], y);
      const float angle = glm::length(w);
      if (angle < 1e-12f) continue;
      const glm::quat q = glm::angleAxis(angle, w / angle);
      for (size_t m = k + 1; m <= n; ++m) p[m] = p[k] + q * (p[m] - p[k]);
    }
  }
  return it;
}

int solve_ik(Solver solver, std::span<glm::vec3> points, std::span<const float> lengths, const glm::vec3& goal,
             const IkParams& params) {
  switch (solver) {
    case Solver::kCcd: return solve_ccd(points, lengths, goal, params);
    case Solver::kJacobian: return solve_jacobian(points, lengths, goal, params);
    case Solver::kFabrik: break;
  }
  return solve_fabrik(points, lengths, goal, params);
}

}  // namespace chainshift
