// skeleton_from_arrays: a Skeleton from a host engine's joint arrays, validated, reordered
// parent-before-child when needed.
#include <cmath>
#include <unordered_set>

#include "chainshift/io.h"
#include "io_util.h"

namespace chainshift::io {

namespace {

bool finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

bool affine(const glm::mat4& m) { return std::abs(m[0][3]) + std::abs(m[1][3]) + std::abs(m[2][3]) + std::abs(m[3][3] - 1.0f) <= 1e-5f; }

}  // namespace

Result<SkeletonFromArrays> skeleton_from_arrays(const SkeletonArrays& a, const std::string& what) {
  const size_t n = a.names.size();
  const auto joint = [&](size_t j) { return what + ": joint " + std::to_string(j) + " ('" + a.names[j] + "')"; };
  if (n == 0) return Error(what + ": no joints");
  if (a.parents.size() != n)
    return Error(what + ": " + std::to_string(a.parents.size()) + " parent indices for " + std::to_string(n) + " names");
  const bool trs = !a.rest_local.empty(), matrices = !a.rest_local_matrices.empty();
  if (trs == matrices) return Error(what + ": give the rest pose as rest_local or as rest_local_matrices (exactly one of them)");
  if (trs ? a.rest_local.size() != n : a.rest_local_matrices.size() != n)
    return Error(what + ": " + std::to_string(trs ? a.rest_local.size() : a.rest_local_matrices.size()) + " rest transforms for " +
                 std::to_string(n) + " names");
  if (!a.inverse_bind.empty() && a.inverse_bind.size() != n)
    return Error(what + ": " + std::to_string(a.inverse_bind.size()) + " inverse bind matrices for " + std::to_string(n) + " names");
  if (!a.deforms.empty() && a.deforms.size() != n)
    return Error(what + ": " + std::to_string(a.deforms.size()) + " deforms flags for " + std::to_string(n) + " names");
  if (!finite(a.ancestor_world) || !affine(a.ancestor_world)) return Error(what + ": ancestor_world is not a finite affine matrix");

  std::unordered_set<std::string> seen;
  int root = -1;
  for (size_t j = 0; j < n; ++j) {
    if (a.names[j].empty()) return Error(what + ": joint " + std::to_string(j) + " has an empty name");
    if (!seen.insert(a.names[j]).second) return Error(joint(j) + ": duplicate joint name");
    const int p = a.parents[j];
    if (p == static_cast<int>(j)) return Error(joint(j) + ": is its own parent");
    if (p < -1 || p >= static_cast<int>(n))
      return Error(joint(j) + ": parent index " + std::to_string(p) + " out of range (-1 for the root, 0.." + std::to_string(n - 1) + ")");
    if (p == -1) {
      if (root >= 0)
        return Error(joint(j) + ": a second root (joint " + std::to_string(root) + " ('" + a.names[root] +
                     "') is one already; a skeleton has one root)");
      root = static_cast<int>(j);
    }
    if (p > static_cast<int>(j) && !a.allow_reorder)
      return Error(joint(j) + ": its parent " + std::to_string(p) + " ('" + a.names[p] +
                   "') comes after it (parent-before-child order is required with allow_reorder off)");
  }
  if (root < 0) return Error(what + ": no root (no joint has parent -1): the parents form a cycle");

  // Depth-first from the root, children in input order; a joint not reached lies on a cycle.
  std::vector<std::vector<int>> children(n);
  for (size_t j = 0; j < n; ++j)
    if (a.parents[j] >= 0) children[a.parents[j]].push_back(static_cast<int>(j));
  std::vector<int> order, stack{root};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    for (auto it = children[j].rbegin(); it != children[j].rend(); ++it) stack.push_back(*it);
  }
  if (order.size() != n) {
    std::vector<char> reached(n, 0);
    for (int j : order) reached[j] = 1;
    for (size_t j = 0; j < n; ++j)
      if (!reached[j]) return Error(joint(j) + ": its parents form a cycle (it never reaches the root)");
  }
  SkeletonFromArrays out;
  out.joint_of_input.assign(n, -1);
  for (size_t i = 0; i < n; ++i) out.joint_of_input[order[i]] = static_cast<int>(i);

  Skeleton& s = out.skeleton;
  resize_joint_tables(s, n, 1);
  s.ancestor_world = a.ancestor_world;
  if (a.ancestor_world != glm::mat4(1.0f)) s.ancestors.push_back({"ancestor", Transform::from_matrix(a.ancestor_world)});
  for (size_t i = 0; i < n; ++i) {
    const int j = order[i];
    s.names[i] = a.names[j];
    s.parents[i] = a.parents[j] < 0 ? -1 : out.joint_of_input[a.parents[j]];
    if (!a.deforms.empty()) s.deforms[i] = a.deforms[j] ? 1 : 0;
    Transform t;
    if (trs) {
      t = a.rest_local[j];
      const float q = glm::length(t.rotation);
      if (!std::isfinite(q) || !std::isfinite(t.translation.x + t.translation.y + t.translation.z) ||
          !std::isfinite(t.scale.x + t.scale.y + t.scale.z))
        return Error(joint(j) + ": rest transform is not finite");
      if (q < 1e-6f) return Error(joint(j) + ": rest rotation is a zero quaternion");
      t.rotation /= q;
    } else {
      const glm::mat4& m = a.rest_local_matrices[j];
      if (!finite(m)) return Error(joint(j) + ": rest matrix is not finite");
      if (!affine(m)) return Error(joint(j) + ": rest matrix is not affine (its last row is not 0, 0, 0, 1)");
      if (std::abs(glm::determinant(m)) < 1e-12f) return Error(joint(j) + ": rest matrix is singular");
      t = Transform::from_matrix(m);
    }
    s.node_local[i] = t;
  }
  for (size_t i = 0; i < n; ++i) {
    const glm::mat4 parent = s.parents[i] < 0 ? s.ancestor_world : s.bind_world[s.parents[i]];
    if (a.inverse_bind.empty()) {
      s.bind_world[i] = parent * s.node_local[i].matrix();
    } else {
      const glm::mat4& ibm = a.inverse_bind[order[i]];
      if (!finite(ibm) || !affine(ibm)) return Error(joint(order[i]) + ": inverse bind matrix is not a finite affine matrix");
      if (std::abs(glm::determinant(ibm)) < 1e-12f) return Error(joint(order[i]) + ": inverse bind matrix is singular");
      s.bind_world[i] = glm::inverse(ibm);
    }
    s.offset[i] = glm::inverse(s.bind_world[i]);
    s.rest_local[i] = a.inverse_bind.empty() ? s.node_local[i] : Transform::from_matrix(glm::inverse(parent) * s.bind_world[i]);
  }
  try {
    s.validate(what);
  } catch (const Error& e) {
    return e;
  }
  return out;
}

}  // namespace chainshift::io
